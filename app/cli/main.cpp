// `cubedagger`: the headless command-line front-end (no Qt Widgets). Dispatches to sub-commands.

#include <cstdio>
#include <cstring>
#include <string>

#include "commands.hpp"

namespace {

struct Command {
  const char* name;
  int (*fn)(const cubedagger::cli::Args&);
  const char* help;
};

const Command kCommands[] = {
    {"run", cubedagger::cli::cmd_run, "one learning run of a method on a simulated task"},
    {"eval", cubedagger::cli::cmd_eval, "deploy a trained policy alone, clean and disturbed"},
    {"sweep", cubedagger::cli::cmd_sweep, "the simulation study: conditions x seeds x tasks"},
    {"report", cubedagger::cli::cmd_report, "the study's figures (PNG, SVG) and tables"},
    {"build-info", cubedagger::cli::cmd_build_info, "this build's commit, flags, SIMD, CPU"},
    {"inspect", cubedagger::cli::cmd_inspect, "summary of a recorded session"},
    {"replay", cubedagger::cli::cmd_replay, "re-run a recorded session's consensus"},
    {"export", cubedagger::cli::cmd_export, "session -> robomimic HDF5"},
    {"import", cubedagger::cli::cmd_import, "robomimic HDF5 -> session"},
#ifdef CUBEDAGGER_HAVE_SCOOP
    {"scoop-study", cubedagger::cli::cmd_scoop_study,
     "the real-robot protocol on the simulated scooping robot"},
#endif
};

void usage(std::FILE* out) {
  std::fprintf(out,
               "Usage: cubedagger <command> [options]\n\n"
               "CubeDAgger Studio %s, command-line front-end.\n\nCommands:\n",
               CUBEDAGGER_VERSION);
  for (const auto& c : kCommands) std::fprintf(out, "  %-11s %s\n", c.name, c.help);
  std::fprintf(out, "\n'cubedagger <command> --help' describes a command's options.\n");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    usage(stderr);
    return 2;
  }
  const std::string name = argv[1];
  if (name == "--help" || name == "-h" || name == "help") {
    usage(stdout);
    return 0;
  }
  if (name == "--version") {
    std::printf("cubedagger %s\n", CUBEDAGGER_VERSION);
    return 0;
  }
  cubedagger::cli::Args args(argv + 2, argv + argc);
  for (const auto& c : kCommands) {
    if (name == c.name) return c.fn(args);
  }
  std::fprintf(stderr, "cubedagger: unknown command '%s'\n\n", name.c_str());
  usage(stderr);
  return 2;
}
