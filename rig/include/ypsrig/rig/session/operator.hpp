// The operator of a run: who answers the procedure's prompts (a serial
// number, "is the sensor mounted?"). RunSession asks through this interface:
// before anything is recorded for the prompts that fill the run's identity
// (serial, operator, station) when the request has no answer for them, and at
// their place in the run for the others.
//
// Threading: ask() is called on the run's thread and blocks it until the
// operator answers. cancel() may be called from any thread (RunSession's
// stop requests call it): a blocked ask() then returns nullopt soon, and
// every later ask() at once.
#pragma once

#include <atomic>
#include <functional>
#include <iosfwd>
#include <optional>
#include <string>

namespace ypsrig::rig {

struct OperatorPrompt {
  std::string step;  // the prompt step's name
  std::string key;   // what the answer fills: its `into` (serial, operator, ...) or the step name
  std::string text;  // the question
  std::string pattern;  // ECMAScript regex the answer must match ("" = any answer)
};

class Operator {
 public:
  // Called for an answer the implementation refused (answer_problem: not
  // acceptable operator text, or no match) before it asks again; the run logs it.
  using Refused = std::function<void(const std::string& answer, const std::string& why)>;

  virtual ~Operator() = default;
  // The operator's answer, or nullopt: none (end of input, cancelled, no one
  // to ask). The answer is checked again by the run (a mismatch FAILs the
  // prompt step, or refuses the run before it is recorded). `refused` may be
  // empty.
  virtual std::optional<std::string> ask(const OperatorPrompt& prompt, const Refused& refused) = 0;
  // Ends a blocked ask() and refuses later ones. Thread-safe.
  virtual void cancel() = 0;
};

// The operator at a terminal or a script feeding standard input: asks on
// `out` (nullable), reads a line from `in`; an answer with a problem is asked
// again, up to `asks` times in all (1 for a script: kTerminalAsks for a
// person at a terminal). cancel() cannot interrupt a read already waiting
// on `in` (a stream has no way to); it refuses the asks that follow.
class ConsoleOperator final : public Operator {
 public:
  static constexpr int kTerminalAsks = 5;
  ConsoleOperator(std::istream& in, std::ostream* out, int asks);
  std::optional<std::string> ask(const OperatorPrompt& prompt, const Refused& refused) override;
  void cancel() override { cancelled_.store(true); }

 private:
  std::istream& in_;
  std::ostream* out_;
  int asks_;
  std::atomic<bool> cancelled_{false};
};

}  // namespace ypsrig::rig
