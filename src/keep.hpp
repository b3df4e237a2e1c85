// cli::keep(hook, name, value): a case names the running state a restart must carry besides the
// simulator (counters, histories). The run control's hook saves it in checkpoints and loads
// it on --restart (run_control.hpp); other hooks (VtkOutput, NoHook, tests' lambdas) ignore it.
// Apart from run_control.hpp so that scene headers need neither HDF5 nor the command line.
#pragma once

#include <string>

namespace dem::cli {
template <class Hook, class T>
void keep(Hook& hook, const std::string& name, T& x) {
  if constexpr (requires { hook.keep(name, x); }) hook.keep(name, x);
}
}  // namespace dem::cli
