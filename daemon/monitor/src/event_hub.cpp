#include "tank/monitor/event_hub.hpp"

#include <algorithm>
#include <cstring>

namespace tank::monitor {

EventHub::EventHub(std::size_t replay, std::size_t slack, std::size_t max_clients, Wake wake_fn)
    : slots_(replay + std::max<std::size_t>(slack, 1)), replay_(replay), max_clients_(max_clients), wake_(wake_fn) {}

void EventHub::set_preamble(std::string preamble) {
  std::lock_guard lock(mu_);
  preamble_ = std::move(preamble);
}

void EventHub::push(std::string message) {
  std::vector<void*> parked;
  {
    std::lock_guard lock(mu_);
    // Assigning into the slot reuses its buffer once the ring has wrapped.
    slots_[end_ % slots_.size()] = std::move(message);
    ++end_;
    parked = unpark_all_locked();
  }
  wake(parked);
}

std::vector<void*> EventHub::unpark_all_locked() {
  std::vector<void*> out;
  for (Client* c : clients_) {
    if (c->parked) {
      c->parked = false;
      out.push_back(c->connection);
    }
  }
  return out;
}

void EventHub::wake(const std::vector<void*>& connections) const {
  if (wake_ == nullptr) return;
  for (void* c : connections) wake_(c);
}

EventHub::Client* EventHub::open(void* connection) {
  std::lock_guard lock(mu_);
  if (clients_.size() >= max_clients_ || closed_) {
    ++refused_;
    return nullptr;
  }
  auto* c = new Client;
  c->connection = connection;
  c->next = end_ > replay_ ? end_ - replay_ : 0;
  clients_.push_back(c);
  return c;
}

EventHub::Read EventHub::read(Client& c, char* buf, std::size_t max, std::size_t& n, Park park) {
  n = 0;
  std::lock_guard lock(mu_);
  if (closed_) return Read::closed;
  const std::uint64_t oldest = end_ > slots_.size() ? end_ - slots_.size() : 0;
  if (c.next < oldest) {
    ++dropped_;
    return Read::lost;
  }
  if (c.preamble_sent < preamble_.size()) {
    n = std::min(max, preamble_.size() - c.preamble_sent);
    std::memcpy(buf, preamble_.data() + c.preamble_sent, n);
    c.preamble_sent += n;
  }
  while (n < max && c.next < end_) {
    const std::string& m = slots_[c.next % slots_.size()];
    const std::size_t take = std::min(max - n, m.size() - c.offset);
    std::memcpy(buf + n, m.data() + c.offset, take);
    n += take;
    c.offset += take;
    if (c.offset == m.size()) {
      ++c.next;
      c.offset = 0;
    }
  }
  if (n > 0) return Read::data;
  c.parked = true;
  if (park != nullptr) park(c.connection);
  return Read::parked;
}

void EventHub::close(Client* c) {
  if (c == nullptr) return;
  {
    std::lock_guard lock(mu_);
    clients_.erase(std::remove(clients_.begin(), clients_.end(), c), clients_.end());
  }
  delete c;
}

void EventHub::shutdown() {
  std::vector<void*> parked;
  {
    std::lock_guard lock(mu_);
    closed_ = true;
    parked = unpark_all_locked();
  }
  wake(parked);
}

std::size_t EventHub::clients() const {
  std::lock_guard lock(mu_);
  return clients_.size();
}
std::uint64_t EventHub::refused() const {
  std::lock_guard lock(mu_);
  return refused_;
}
std::uint64_t EventHub::dropped() const {
  std::lock_guard lock(mu_);
  return dropped_;
}
std::uint64_t EventHub::pushed() const {
  std::lock_guard lock(mu_);
  return end_;
}

}  // namespace tank::monitor
