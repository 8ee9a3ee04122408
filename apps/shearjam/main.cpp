// shearjam: dense suspensions of 2D particles sheared between rough walls.
#include <iostream>
#include <string>
#include <vector>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "commands.hpp"

namespace {
/// The implicit stepper's sparse LDL^T (Eigen) allocates its permuted copy of the Newton matrix
/// and its orderings afresh at every factorisation; with glibc's default thresholds (large
/// blocks mapped, freed heap tops given back) those allocations kept faulting their pages in
/// again (4.4 % of the paper scene's samples in page faults, 2.6 % in memmove). Freed memory
/// is kept instead: blocks up to 32 MB (glibc's largest threshold) come from the heap and the
/// heap is not trimmed below 1 GB. Numbers are unchanged (docs/performance.md, session 9).
/// Blocks above 32 MB (particle arrays of huge scenes) are still mapped and given back.
void keep_freed_memory() {
#if defined(__GLIBC__)
  mallopt(M_MMAP_THRESHOLD, 32 * 1024 * 1024);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
#endif
}

void usage(std::ostream& out) {
  out << "Usage: shearjam COMMAND [OPTIONS]\n\n"
         "Commands:\n"
         "  run       run the shear-reversal protocol on a scene (the embedded default if none)\n"
         "  sweep     a study (scene x sweep axes) as one run per point and realization, on local\n"
         "            cores, GNU parallel hosts or a Slurm job array\n"
         "  collect   the state of every run of a sweep and their merged summaries\n"
         "  contact   pair contact geometry of shapes read from standard input (--batch)\n"
         "  info      the compiled-in variants and policies\n\n"
         "'shearjam COMMAND --help' describes each command.\n";
}
}  // namespace

int main(int argc, char** argv) {
  keep_freed_memory();
  if (argc < 2) {
    usage(std::cerr);
    return 2;
  }
  const std::string command = argv[1];
  const std::vector<std::string> args(argv + 2, argv + argc);
  try {
    if (command == "run") return shearjam::app::run_command(args);
    if (command == "sweep") return shearjam::app::sweep_command(args);
    if (command == "collect") return shearjam::app::collect_command(args);
    if (command == "contact") return shearjam::app::contact_command(args);
    if (command == "info") return shearjam::app::info_command(args);
    if (command == "--help" || command == "-h" || command == "help") {
      usage(std::cout);
      return 0;
    }
  } catch (const std::exception& e) {
    std::cerr << "shearjam " << command << ": " << e.what() << "\n";
    return 3;
  }
  std::cerr << "shearjam: unknown command '" << command << "'\n";
  usage(std::cerr);
  return 2;
}
