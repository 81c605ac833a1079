#pragma once
// Sub-commands of the `cubedagger` command-line tool. Each takes the arguments after its name and
// returns the process exit code (0 success, 1 runtime failure, 2 usage error).

#include <string>
#include <vector>

namespace cubedagger::cli {

using Args = std::vector<std::string>;

int cmd_run(const Args& args);          // one learning run (cmd_run.cpp)
int cmd_eval(const Args& args);         // deploy a trained policy alone (cmd_eval.cpp)
int cmd_sweep(const Args& args);        // conditions x seeds x tasks (cmd_sweep.cpp)
int cmd_report(const Args& args);       // figures from a sweep directory (cmd_report.cpp)
int cmd_build_info(const Args& args);   // this build's fingerprint (cmd_report.cpp)
int cmd_inspect(const Args& args);      // summary of a recorded session (cmd_session.cpp)
int cmd_replay(const Args& args);       // re-run a recorded consensus (cmd_session.cpp)
int cmd_export(const Args& args);       // session -> robomimic HDF5 (cmd_session.cpp)
int cmd_import(const Args& args);       // robomimic HDF5 -> session (cmd_session.cpp)
int cmd_scoop_study(const Args& args);  // real-robot protocol, simulated scooping robot

}  // namespace cubedagger::cli
