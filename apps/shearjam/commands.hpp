// The subcommands of the shearjam app; each takes its own arguments (after the subcommand name)
// and returns the process exit code (0 ok, 2 bad input, 3 a run that stopped on an error).
#pragma once

#include <string>
#include <vector>

namespace shearjam::app {

int collect_command(const std::vector<std::string>& args);
int contact_command(const std::vector<std::string>& args);
int info_command(const std::vector<std::string>& args);
int run_command(const std::vector<std::string>& args);
int sweep_command(const std::vector<std::string>& args);

/// `git describe --always --dirty` of the tree the binary was built from (made at build time).
const char* git_revision();

}  // namespace shearjam::app
