// The operator's acknowledgement of a latched safety state, from the request
// to its answer: the handler forwards it and waits for the RT loop's outcome;
// the I/O thread tells from the loop's events what was released; the answer
// names it, or says that nothing was latched; the control socket answers the
// waiting client in order, holds its later requests meanwhile, and answers
// with an error when no outcome comes. The journal entries of the diagnosis's
// events are here too.
#include <chrono>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "command_fixture.hpp"
#include "tank/daemon/command_handler.hpp"
#include "tank/daemon/command_server.hpp"
#include "tank/daemon/command_stream.hpp"
#include "tank/daemon/event_entries.hpp"
#include "tank/daemon/journal.hpp"
#include "tank/sys/clock.hpp"

namespace {

using namespace tank::daemon::command_test;
using tank::control::FaultClass;
using tank::control::SafetyState;
using tank::control::SensorVerdict;
using tank::daemon::AcknowledgeOutcome;
using tank::daemon::CommandStats;
using tank::daemon::CommandStream;
using tank::daemon::LatchTracker;
using tank::daemon::LoopEvent;

LoopEvent transition(SafetyState from, SafetyState to) {
  LoopEvent e;
  e.type = LoopEvent::Type::state_changed;
  e.from = from;
  e.to = to;
  return e;
}

LoopEvent ack_outcome(bool applied, std::uint64_t cycle = 77) {
  LoopEvent e;
  e.type = applied ? LoopEvent::Type::command_applied : LoopEvent::Type::command_rejected;
  e.command = RtCommand::Type::acknowledge;
  e.cycle = cycle;
  return e;
}

// ------------------------------------------------------------ the handler

TEST(Acknowledge, IsForwardedAndAwaitsTheLoopsOutcome) {
  const CommandResult r = handle_command(R"({"cmd":"acknowledge"})", context(Ctx::socketcan));
  ASSERT_TRUE(r.ok);
  ASSERT_TRUE(r.rt.has_value());
  EXPECT_EQ(r.rt->type, RtCommand::Type::acknowledge);
  EXPECT_TRUE(r.await_outcome) << "only the loop knows whether a state was latched";
  EXPECT_FALSE(handle_command(R"({"cmd":"status"})", context(Ctx::sim)).await_outcome);
}

TEST(Acknowledge, AnswerNamesTheReleasedStateAndTheClassCleared) {
  AcknowledgeOutcome o;
  o.released = true;
  o.released_state = SafetyState::sensor_jump;
  o.fault_class = FaultClass::sensor;
  o.cycle = 1234;
  const CommandResult r = tank::daemon::acknowledge_response(o);
  EXPECT_TRUE(r.ok);
  EXPECT_EQ(r.response, R"({"ok":true,"cmd":"acknowledge","released":"sensor_jump","fault_class":"sensor","cycle":1234})");
  o.fault_class.reset();
  o.released_state.reset();
  EXPECT_EQ(tank::daemon::acknowledge_response(o).response,
            R"({"ok":true,"cmd":"acknowledge","released":null,"cycle":1234})")
      << "released, but its transition was not seen";
}

TEST(Acknowledge, NothingLatchedIsAnErrorNamingTheState) {
  AcknowledgeOutcome o;
  o.released = false;
  o.state = SafetyState::running;
  const CommandResult r = tank::daemon::acknowledge_response(o);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.response, err("nothing to acknowledge: no safety state is latched (state running)"));
}

// ------------------------------------------------- what the I/O thread knows

TEST(LatchTrackerTest, ReleasedIsTheLatchedStateTheTransitionsShowed) {
  LatchTracker t;
  t.see(transition(SafetyState::running, SafetyState::sensor_flatline));
  t.see(transition(SafetyState::sensor_flatline, SafetyState::driver_fault));  // above a latched state
  EXPECT_EQ(t.latched(), SafetyState::sensor_flatline) << "a driver fault hides the latch, does not release it";
  const LoopEvent applied = ack_outcome(true, 500);
  t.see(applied);
  const AcknowledgeOutcome o = t.take_outcome(applied, SafetyState::driver_fault);
  EXPECT_TRUE(o.released);
  EXPECT_EQ(o.released_state, SafetyState::sensor_flatline);
  EXPECT_EQ(o.cycle, 500U);
  EXPECT_FALSE(t.latched().has_value());

  // A second acknowledge with nothing latched since does not repeat the first's state.
  t.see(applied);
  EXPECT_FALSE(t.take_outcome(applied, SafetyState::running).released_state.has_value());
}

TEST(LatchTrackerTest, TheLoopsAcknowledgedEventSaysWhatWasReleasedAndItsClass) {
  LatchTracker t;
  LoopEvent ack;
  ack.type = LoopEvent::Type::acknowledged;
  ack.from = SafetyState::fault_stop;
  ack.fault_class = FaultClass::leak;
  t.see(ack);
  const LoopEvent applied = ack_outcome(true);
  t.see(applied);
  const AcknowledgeOutcome o = t.take_outcome(applied, SafetyState::running);
  EXPECT_EQ(o.released_state, SafetyState::fault_stop);
  EXPECT_EQ(o.fault_class, FaultClass::leak);
}

TEST(LatchTrackerTest, RejectedMeansNothingWasLatched) {
  LatchTracker t;
  t.see(transition(SafetyState::running, SafetyState::accommodation_limit));
  const LoopEvent rejected = ack_outcome(false);
  t.see(rejected);
  const AcknowledgeOutcome o = t.take_outcome(rejected, SafetyState::running);
  EXPECT_FALSE(o.released);
  EXPECT_EQ(o.state, SafetyState::running);
  EXPECT_FALSE(t.latched().has_value()) << "the loop's word over what this thread saw";
}

TEST(LatchTrackerTest, StatesThatDoNotLatchAreNotRemembered) {
  LatchTracker t;
  t.see(transition(SafetyState::running, SafetyState::pump_fault));
  t.see(transition(SafetyState::pump_fault, SafetyState::accommodation_impossible));
  EXPECT_FALSE(t.latched().has_value());
}

// ---------------------------------------------------------- the stream

TEST(AcknowledgeStream, LaterRequestsWaitForTheOutcomeAndAnswersStayInOrder) {
  CommandStream cs;
  CommandStats stats;
  const CommandStream::Handler handler = [](std::string_view line) { return handle_command(line, context(Ctx::sim)); };
  std::vector<RtCommand> forwarded;
  const CommandStream::Forward forward = [&](const RtCommand& c) {
    forwarded.push_back(c);
    return true;
  };
  cs.receive("{\"cmd\":\"acknowledge\"}\n{\"cmd\":\"status\"}\n");
  cs.receive_eof();
  cs.process(handler, forward, stats);
  EXPECT_TRUE(cs.awaiting());
  EXPECT_EQ(cs.pending(), 0U) << "no answer before the loop's";
  EXPECT_FALSE(cs.done()) << "the peer shut down writing, but its answer is still to come";
  EXPECT_EQ(stats.awaited, 1U);
  cs.process(handler, forward, stats);
  EXPECT_EQ(stats.requests, 1U) << "the status request waits";

  cs.complete(R"({"ok":true,"cmd":"acknowledge","released":"sensor_jump","cycle":3})", true, stats);
  cs.process(handler, forward, stats);
  EXPECT_EQ(std::string(cs.pending_output()),
            std::string(R"({"ok":true,"cmd":"acknowledge","released":"sensor_jump","cycle":3})") + "\n" + kStatusOk +
                "\n");
  EXPECT_TRUE(cs.done());
  EXPECT_EQ(stats.errors, 0U);
  ASSERT_EQ(forwarded.size(), 1U);
}

TEST(AcknowledgeStream, ARejectedOutcomeCountsAsAnError) {
  CommandStream cs;
  CommandStats stats;
  cs.receive("{\"cmd\":\"acknowledge\"}\n");
  cs.process([](std::string_view line) { return handle_command(line, context(Ctx::sim)); },
             [](const RtCommand&) { return true; }, stats);
  cs.complete(err("nothing to acknowledge: no safety state is latched (state running)"), false, stats);
  EXPECT_EQ(stats.errors, 1U);
  cs.complete("{}", true, stats);  // nothing awaited: ignored
  EXPECT_EQ(std::count(cs.pending_output().begin(), cs.pending_output().end(), '\n'), 1);
}

TEST(AcknowledgeStream, BusyRingAnswersAtOnce) {
  CommandStream cs;
  CommandStats stats;
  cs.receive("{\"cmd\":\"acknowledge\"}\n");
  cs.process([](std::string_view line) { return handle_command(line, context(Ctx::sim)); },
             [](const RtCommand&) { return false; }, stats);
  EXPECT_FALSE(cs.awaiting());
  EXPECT_EQ(std::string(cs.pending_output()), err("busy: command queue full, retry") + "\n");
}

// ---------------------------------------------------------- the socket

TEST_F(CommandServerTest, AcknowledgeIsAnsweredWithTheLoopsOutcomeInOrder) {
  start();
  Client a = connect();
  Client b = connect();
  send_all(a, "{\"cmd\":\"acknowledge\"}\n{\"cmd\":\"status\"}\n");
  pump_for(std::chrono::milliseconds(20));
  send_all(b, "{\"cmd\":\"acknowledge\"}\n");
  pump_for(std::chrono::milliseconds(20));
  EXPECT_EQ(read_line(a, std::chrono::milliseconds(30)), std::nullopt) << "no answer before the loop's outcome";
  EXPECT_EQ(server_->awaiting_count(), 2U);
  ASSERT_EQ(forwarded_.size(), 2U);

  server_->complete_oldest(R"({"ok":true,"cmd":"acknowledge","released":"sensor_jump","cycle":9})", true);
  EXPECT_EQ(read_line(a), R"({"ok":true,"cmd":"acknowledge","released":"sensor_jump","cycle":9})");
  EXPECT_EQ(read_line(a), kStatusOk) << "the request after it, answered after it";
  server_->complete_oldest(err("nothing to acknowledge: no safety state is latched (state running)"), false);
  EXPECT_EQ(read_line(b), err("nothing to acknowledge: no safety state is latched (state running)"));
  EXPECT_EQ(server_->awaiting_count(), 0U);
  EXPECT_EQ(server_->stats().errors, 1U);
}

TEST_F(CommandServerTest, AcknowledgeWithoutAnOutcomeGetsAnErrorAndTheLateOutcomeIsDropped) {
  start();
  Client a = connect();
  send_all(a, "{\"cmd\":\"acknowledge\"}\n");
  pump_for(std::chrono::milliseconds(20));
  server_->expire(tank::sys::monotonic_ns());
  EXPECT_EQ(read_line(a, std::chrono::milliseconds(30)), std::nullopt) << "not yet timed out";
  server_->expire(tank::sys::monotonic_ns() + CommandServer::kOutcomeTimeoutNs + 1);
  const auto timed_out = read_line(a);
  ASSERT_TRUE(timed_out.has_value());
  EXPECT_TRUE(timed_out->starts_with(R"({"ok":false,"error":"the RT loop did not report)")) << *timed_out;

  // The late outcome belongs to the expired request, not to the next one.
  send_all(a, "{\"cmd\":\"acknowledge\"}\n");
  pump_for(std::chrono::milliseconds(20));
  server_->complete_oldest(R"({"ok":true,"cmd":"acknowledge","released":"fault_stop","cycle":1})", true);
  EXPECT_EQ(read_line(a, std::chrono::milliseconds(30)), std::nullopt);
  server_->complete_oldest(R"({"ok":true,"cmd":"acknowledge","released":"sensor_jump","cycle":2})", true);
  EXPECT_EQ(read_line(a), R"({"ok":true,"cmd":"acknowledge","released":"sensor_jump","cycle":2})");
}

TEST_F(CommandServerTest, AnOutcomeForAClientThatLeftIsDropped) {
  start();
  {
    Client gone = connect();
    send_all(gone, "{\"cmd\":\"acknowledge\"}\n");
    pump_for(std::chrono::milliseconds(20));
  }
  pump_for(std::chrono::milliseconds(20));
  Client next = connect();  // may get the same fd number
  send_all(next, "{\"cmd\":\"acknowledge\"}\n");
  pump_for(std::chrono::milliseconds(20));
  server_->complete_oldest(R"({"ok":true,"cmd":"acknowledge","released":"fault_stop","cycle":1})", true);
  EXPECT_EQ(read_line(next, std::chrono::milliseconds(30)), std::nullopt) << "the first outcome was the gone one's";
  server_->complete_oldest(R"({"ok":true,"cmd":"acknowledge","released":"sensor_jump","cycle":2})", true);
  EXPECT_EQ(read_line(next), R"({"ok":true,"cmd":"acknowledge","released":"sensor_jump","cycle":2})");
}

// ------------------------------------------------------ the journal entries

std::vector<std::string> fields_of(const tank::daemon::EventEntry& e) {
  return tank::daemon::journal::field_entries(e.fields);
}

bool has(const std::vector<std::string>& v, const std::string& entry) {
  return std::find(v.begin(), v.end(), entry) != v.end();
}

TEST(ExperimentEvents, AStartAndEachEndAreLoggedAndASafetyAbortNamesTheState) {
  LoopEvent e;
  e.type = LoopEvent::Type::experiment_started;
  e.cycle = 80;
  e.count = 3;
  e.value_a = 240.0;
  e.value_b = 1.0;
  auto entry = tank::daemon::experiment_entry(e);
  EXPECT_EQ(entry.level, spdlog::level::info);
  EXPECT_EQ(entry.message, "experiment 3 started (cycle 80): 240 s, faults emulated by tankd");
  EXPECT_TRUE(has(fields_of(entry), "TANKD_EVENT=experiment"));
  EXPECT_TRUE(has(fields_of(entry), "TANKD_RESULT=started"));
  EXPECT_TRUE(has(fields_of(entry), "TANKD_EXPERIMENT_RUN=3"));

  e.type = LoopEvent::Type::experiment_ended;
  e.cycle = 2480;
  e.value_a = 24.0;
  e.experiment_end = tank::experiment::ExperimentEnd::completed;
  entry = tank::daemon::experiment_entry(e);
  EXPECT_EQ(entry.level, spdlog::level::info);
  EXPECT_TRUE(has(fields_of(entry), "TANKD_RESULT=completed"));

  e.experiment_end = tank::experiment::ExperimentEnd::aborted_safety;
  e.to = tank::control::SafetyState::sensor_timeout;
  entry = tank::daemon::experiment_entry(e);
  EXPECT_EQ(entry.level, spdlog::level::warn);
  EXPECT_EQ(entry.message,
            "experiment 3 ended (cycle 2480, 24.000 s into it): aborted_safety by the safety state sensor_timeout; "
            "setpoint and law back to the configuration's, emulations cleared");
  EXPECT_TRUE(has(fields_of(entry), "TANKD_RESULT=aborted_safety"));
  EXPECT_TRUE(has(fields_of(entry), "TANKD_STATE=sensor_timeout"));
}

TEST(DiagnosisEvents, FaultIsolatedNamesTheClassAndItsMagnitude) {
  LoopEvent e;
  e.type = LoopEvent::Type::fault_isolated;
  e.cycle = 4200;
  e.fault_class = FaultClass::leak;
  e.value_a = 2.5e-5;  // m^3/s
  e.value_b = 1.8;
  const auto entry = tank::daemon::fault_isolated_entry(e);
  EXPECT_EQ(entry.level, spdlog::level::warn);
  EXPECT_EQ(entry.message, "diagnosis: leak fault isolated (cycle 4200): lost flow 1.5 L/min, 1.8 s after its onset");
  const auto f = fields_of(entry);
  EXPECT_TRUE(has(f, "TANKD_EVENT=fault_isolated"));
  EXPECT_TRUE(has(f, "TANKD_CYCLE=4200"));
  EXPECT_TRUE(has(f, "TANKD_FAULT_CLASS=leak"));
  EXPECT_TRUE(has(f, "TANKD_SENSOR_CHECK=ok"));
  EXPECT_TRUE(has(f, "TANKD_LEAK_FLOW_M3_S=2.5e-05"));
  EXPECT_TRUE(has(f, "TANKD_ISOLATION_DELAY_S=1.800"));
}

TEST(DiagnosisEvents, EachClassHasItsOwnMagnitudeField) {
  LoopEvent e;
  e.type = LoopEvent::Type::fault_isolated;
  e.value_b = std::numeric_limits<double>::quiet_NaN();

  e.fault_class = FaultClass::pump;
  e.value_a = 0.7;
  auto entry = tank::daemon::fault_isolated_entry(e);
  EXPECT_EQ(entry.message, "diagnosis: pump fault isolated (cycle 0): alpha 0.70");
  EXPECT_TRUE(has(fields_of(entry), "TANKD_ALPHA=0.7000"));

  e.fault_class = FaultClass::sensor;
  e.sensor_verdict = SensorVerdict::jump;
  e.value_a = -0.12;
  entry = tank::daemon::fault_isolated_entry(e);
  EXPECT_EQ(entry.message, "diagnosis: sensor fault isolated (cycle 0): offset -120.0 mm, sensor check jump");
  EXPECT_TRUE(has(fields_of(entry), "TANKD_SENSOR_OFFSET_M=-0.12"));
  EXPECT_TRUE(has(fields_of(entry), "TANKD_SENSOR_CHECK=jump"));

  e.fault_class = FaultClass::unknown;
  e.sensor_verdict = SensorVerdict::ok;
  e.value_a = std::numeric_limits<double>::quiet_NaN();
  entry = tank::daemon::fault_isolated_entry(e);
  EXPECT_EQ(entry.message, "diagnosis: unknown fault isolated (cycle 0): no structured residual explains it");
  for (const auto& x : fields_of(entry)) EXPECT_FALSE(x.find("nan") != std::string::npos) << x;
}

TEST(DiagnosisEvents, AcknowledgedNamesTheReleasedState) {
  LoopEvent e;
  e.type = LoopEvent::Type::acknowledged;
  e.cycle = 99;
  e.from = SafetyState::accommodation_limit;
  e.fault_class = FaultClass::pump_or_leak;
  const auto entry = tank::daemon::acknowledged_entry(e);
  EXPECT_EQ(entry.level, spdlog::level::info);
  EXPECT_EQ(entry.message,
            "safety: accommodation_limit released by the operator's acknowledgement (cycle 99; fault class "
            "pump_or_leak cleared); the next cycles judge afresh");
  const auto f = fields_of(entry);
  EXPECT_TRUE(has(f, "TANKD_EVENT=acknowledged"));
  EXPECT_TRUE(has(f, "TANKD_FROM=accommodation_limit"));
  EXPECT_TRUE(has(f, "TANKD_FAULT_CLASS=pump_or_leak"));
}

}  // namespace
