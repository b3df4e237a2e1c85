// cli::keep(hook, name, value): a case names the running state a restart must carry besides the
// simulator (counters, histories). The run control's hook saves it in checkpoints and loads
// it on --restart (run_control.hpp); other hooks (VtkOutput, NoHook, tests' lambdas) ignore it.
// cli::adds_grains(hook, grains, speed): a case that adds grains after its first hook call
// (impact: the projectile, once the bed has relaxed) says so, before that call: a restart file
// may then hold `grains` grains, and the resolution check counts `speed` among the speeds.
// Apart from run_control.hpp so that scene headers need neither HDF5 nor the command line.
#pragma once

#include <cstddef>
#include <string>

namespace dem::cli {
template <class Hook, class T>
void keep(Hook& hook, const std::string& name, T& x) {
  if constexpr (requires { hook.keep(name, x); }) hook.keep(name, x);
}
template <class Hook>
void adds_grains(Hook& hook, std::size_t grains, double speed) {
  if constexpr (requires { hook.adds_grains(grains, speed); }) hook.adds_grains(grains, speed);
}
}  // namespace dem::cli
