// The paper's model in its gross reading (PourninGross, "pournin_gross"): each unloading aims
// at e_n^2 W - R, W the gross work of all loading phases and R what was already given back.
// It is a policy of the paper's model and lives in pournin.hpp (derivation there and in
// docs/pournin_gross.md); this header only lets CMake's model list name it.
#pragma once

#include "pournin.hpp"
