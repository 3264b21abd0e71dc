#include "ypsrig/rig/session/operator.hpp"

#include "ypsrig/rig/operator_text.hpp"

namespace ypsrig::rig {

ConsoleOperator::ConsoleOperator(std::istream& in, std::ostream* out, int asks)
    : in_(in), out_(out), asks_(asks) {}

std::optional<std::string> ConsoleOperator::ask(const OperatorPrompt& prompt,
                                                const Refused& refused) {
  if (cancelled_.load()) return std::nullopt;
  return ask_operator(in_, out_, prompt.text, prompt.pattern, asks_, refused);
}

}  // namespace ypsrig::rig
