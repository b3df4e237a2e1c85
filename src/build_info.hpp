// Where a binary comes from (issue 10): written into every run's provenance.json. The values
// are fixed when CMake configures the build (build_info.cpp.in); the commit is re-read at each
// configure and whenever git's HEAD moves.
#pragma once

namespace dem::build_info {
extern const char* const version;
extern const char* const git_commit;  // "unknown" outside a git checkout
extern const bool git_dirty;          // uncommitted changes to tracked files at configure time
extern const char* const build_type;
extern const char* const compiler;
}  // namespace dem::build_info
