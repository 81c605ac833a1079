// The session sub-commands: `cubedagger inspect`, `replay`, `export` and `import` on recorded
// session files (record/).

#include <cstdio>
#include <iostream>

#include "args.hpp"
#include "commands.hpp"
#include "cubedagger/record/robomimic.hpp"
#include "cubedagger/record/session_store.hpp"
#include "cubedagger/record/session_tools.hpp"

namespace cubedagger::cli {

using namespace study;  // the study library the commands call

int cmd_inspect(const Args& args) {
  return guarded("inspect", [&] {
    ArgParser p("inspect",
                "Summary of a recorded session: its episodes, steps, durations and methods, with\n"
                "each episode's Diff (mean |a - a^c| over steps with an expert) and score (sum of\n"
                "rewards). Reads only: the file is never changed.");
    p.positional("FILE", "session file (.cdsession)")
        .flag("check",
              "also check everything: SQLite's integrity_check, every step's, episode's and "
              "policy's checksum, and that no step, episode or policy was deleted (reads the "
              "whole file); exit code 1 when anything is wrong");
    if (!p.parse(args)) return 0;
    record::SessionStore store(p.get("FILE"), record::OpenMode::kReadOnly);
    std::cout << record::format_summary(record::summarize(store));
    if (p.flag_set("check")) {
      const std::string check = store.verify();
      std::cout << "\ncheck: " << check << "\n";
      if (check.rfind("ok", 0) != 0) {
        std::cerr << "cubedagger inspect: '" << p.get("FILE")
                  << "' is damaged: its stored data no longer matches its checksums. Use a "
                     "backup copy; 'sqlite3 FILE .recover' on a copy may save the rest.\n";
        return 1;
      }
    }
    return 0;
  });
}

int cmd_replay(const Args& args) {
  return guarded("replay", [&] {
    ArgParser p("replay",
                "Re-run the recorded consensus (or switching rule) of an episode from its stored\n"
                "candidates, means, scales and expert actions, with the method and parameters\n"
                "stored in the session, and check that it reproduces the recorded executed\n"
                "actions. Exit code 0 when every step matches, 1 otherwise.");
    p.positional("FILE", "session file (.cdsession)")
        .option("episode", "N", "episode to replay (see `cubedagger inspect`)")
        .flag("all", "replay every episode that holds agent candidates")
        .option("tolerance", "T", "largest accepted |recomputed - recorded| per dimension",
                "1e-12");
    if (!p.parse(args)) return 0;
    if (p.flag_set("all") == p.given("episode"))
      throw UsageError("give either --episode N or --all");
    const double tolerance = p.get_double("tolerance", 0.0, 1.0);
    record::SessionStore store(p.get("FILE"), record::OpenMode::kReadOnly);
    std::vector<std::int64_t> episodes;
    if (p.flag_set("all")) {
      for (const auto& e : store.episodes())
        if (e.heads > 0) episodes.push_back(e.episode);
      if (episodes.empty()) throw std::runtime_error("the session holds no agent candidates");
    } else {
      episodes.push_back(p.get_int("episode", 0, 1LL << 53));
    }
    bool all_ok = true;
    for (std::int64_t e : episodes) {
      const record::ReplayResult r = record::replay_episode(store, e, tolerance);
      std::printf("episode %lld (%s, rule %s): %lld steps, %lld mismatches, max |error| %.3g",
                  static_cast<long long>(r.episode), r.method.c_str(), r.rule.c_str(),
                  static_cast<long long>(r.steps), static_cast<long long>(r.mismatches),
                  r.max_abs_error);
      if (r.fault_steps > 0)
        std::printf(", %lld policy-fault steps", static_cast<long long>(r.fault_steps));
      if (!r.ok())
        std::printf(" -- FIRST MISMATCH AT STEP %lld",
                    static_cast<long long>(r.first_mismatch_step));
      std::printf("\n");
      all_ok = all_ok && r.ok();
    }
    std::printf("%s\n", all_ok ? "replay reproduces the recorded executed actions"
                               : "replay DIFFERS from the recorded executed actions");
    return all_ok ? 0 : 1;
  });
}

int cmd_export(const Args& args) {
  return guarded("export", [&] {
    ArgParser p("export",
                "Write a session in the robomimic HDF5 layout (data/demo_N/obs/state, actions,\n"
                "rewards, dones; env_args as an attribute of data). `actions` are the expert's\n"
                "labels where a step had one and the executed action elsewhere; the executed\n"
                "actions are in demo_N/executed_actions and has_expert marks the labels. The\n"
                "file is written to OUT.partial and renamed when complete.");
    p.positional("FILE", "session file (.cdsession)")
        .positional("OUT", "robomimic HDF5 file to write")
        .flag("teach-only", "leave out deployment (agent-only) episodes");
    if (!p.parse(args)) return 0;
    record::SessionStore store(p.get("FILE"), record::OpenMode::kReadOnly);
    record::ExportOptions o;
    o.teach_only = p.flag_set("teach-only");
    const record::ExportResult r = record::export_robomimic(store, p.get("OUT"), o);
    std::printf("wrote %s: %lld demos, %lld samples\n", p.get("OUT").c_str(),
                static_cast<long long>(r.demos), static_cast<long long>(r.samples));
    return 0;
  });
}

int cmd_import(const Args& args) {
  return guarded("import", [&] {
    ArgParser p("import",
                "Read a robomimic HDF5 file (obs/state, or every obs/ key side by side in name\n"
                "order) into a new session file: one teaching episode per demo, the actions as\n"
                "the expert's labels. The session can then be inspected, exported, or used as the\n"
                "starting dataset of a teaching session.");
    p.positional("FILE", "robomimic HDF5 file")
        .positional("OUT", "session file to create (must not exist)");
    if (!p.parse(args)) return 0;
    const record::ImportedDemos demos = record::import_robomimic(p.get("FILE"));
    record::write_imported_session(demos, p.get("OUT"));
    std::printf("wrote %s: %zu episodes, %lld samples, state %d, actions %d\n",
                p.get("OUT").c_str(), demos.demos.size(), static_cast<long long>(demos.samples()),
                demos.state_dim, demos.action_dim);
    return 0;
  });
}

}  // namespace cubedagger::cli
