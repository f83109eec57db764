// tank::monitor's event hub: the preamble and window for a new client, the
// slack beyond which a slow client is dropped, the client limit, bounded memory.
#include <gtest/gtest.h>

#include <string>

#include "tank/monitor/event_hub.hpp"

namespace {

using namespace tank::monitor;

std::string read_all(EventHub& hub, EventHub::Client& c, std::size_t block, EventHub::Read* last = nullptr) {
  std::string out;
  char buf[64];
  for (;;) {
    std::size_t n = 0;
    const EventHub::Read r = hub.read(c, buf, std::min(block, sizeof buf), n, nullptr);
    if (last != nullptr) *last = r;
    if (r != EventHub::Read::data) return out;
    out.append(buf, n);
  }
}

TEST(EventHub, NewClientsGetThePreambleAndTheWindowThenLiveEvents) {
  EventHub hub(/*replay=*/3, /*slack=*/2, /*max_clients=*/4, nullptr);
  hub.set_preamble("P;");
  // Built in place: GCC 12's -O3 -Wrestrict misfires on "e" + std::to_string(i) + ";".
  for (const char* e : {"e0;", "e1;", "e2;", "e3;", "e4;"}) hub.push(e);
  EventHub::Client* c = hub.open(nullptr);
  ASSERT_NE(c, nullptr);
  EventHub::Read r{};
  EXPECT_EQ(read_all(hub, *c, 4, &r), "P;e2;e3;e4;");
  EXPECT_EQ(r, EventHub::Read::parked);
  EXPECT_TRUE(c->parked);
  hub.push("e5;");
  EXPECT_FALSE(c->parked);  // woken by the push
  EXPECT_EQ(read_all(hub, *c, 2), "e5;");
  hub.close(c);
  EXPECT_EQ(hub.clients(), 0U);
}

TEST(EventHub, AClientFurtherBehindThanTheSlackIsDropped) {
  EventHub hub(2, 2, 4, nullptr);
  EventHub::Client* slow = hub.open(nullptr);
  EventHub::Client* fast = hub.open(nullptr);
  // The ring holds replay + slack = 4 events: the 5th evicts the first.
  for (int i = 0; i < 4; ++i) hub.push("x");
  EXPECT_EQ(read_all(hub, *fast, 64), "xxxx");
  hub.push("y");
  EXPECT_EQ(read_all(hub, *fast, 64), "y");
  EventHub::Read r{};
  EXPECT_EQ(read_all(hub, *slow, 64, &r), "");
  EXPECT_EQ(r, EventHub::Read::lost);
  EXPECT_EQ(hub.dropped(), 1U);
  hub.close(slow);
  hub.close(fast);
}

TEST(EventHub, MaxClientsAndShutdown) {
  EventHub hub(2, 2, 2, nullptr);
  EventHub::Client* a = hub.open(nullptr);
  EventHub::Client* b = hub.open(nullptr);
  EXPECT_EQ(hub.open(nullptr), nullptr);
  EXPECT_EQ(hub.refused(), 1U);
  hub.shutdown();
  EventHub::Read r{};
  read_all(hub, *a, 8, &r);
  EXPECT_EQ(r, EventHub::Read::closed);
  hub.close(a);
  hub.close(b);
}

TEST(EventHub, MemoryIsTheRingsWhateverTheClientsDo) {
  EventHub hub(100, 10, 8, nullptr);
  EXPECT_EQ(hub.capacity(), 110U);
  for (int i = 0; i < 10000; ++i) hub.push(std::string(200, 'a'));
  EXPECT_EQ(hub.pushed(), 10000U);
  EXPECT_EQ(hub.capacity(), 110U);
}

}  // namespace
