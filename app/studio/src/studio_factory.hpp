#pragma once
// Builds the studio's teaching sessions: the simulated tasks (and the simulated scooping robot
// when it is part of the build) with a simulated expert, a simulated human, a SpaceMouse or the
// keyboard as the teacher.

#include <QImage>
#include <memory>
#include <string>

#include "cubedagger/ui/main_window.hpp"

namespace cubedagger::devices {
class SpaceMouse;
}
namespace cubedagger::scoop {
class ScoopRobot;
}

namespace cubedagger::studio {

class SessionRecording;

class StudioFactory final : public ui::SessionFactory {
 public:
  StudioFactory();
  ~StudioFactory() override;
  /// Frames per second of the 3-D scene view at most (0: no 3-D view; the 2-D drawing where
  /// there is one).
  void set_scene_fps(double fps) { scene_fps_ = fps; }
  QStringList tasks() const override;
  QStringList teachers() const override;
  std::unique_ptr<session::TeachingLoop> create(
      const ui::SessionSettings& settings, std::shared_ptr<ui::KeyboardInput> keyboard) override;
  QImage render_scene(const session::Snapshot& snapshot, QSize size) override;
  QString scene_status() const override;
  void scene_mouse(int action, double dx, double dy) override;
  ui::SceneViewStats scene_stats() const override;
  void session_closed() override;
  QString robot_home() override;
  bool open_spacemouse_settings(QWidget* parent) override;
  QString prepare(session::TeachingLoop& loop) override;
  QString session_stopped(const session::TeachingLoop& loop) override;
  ui::EarlierResults earlier_results() const override { return earlier_; }
  bool can_record() const override;
  void set_recording(const QString& path) override;
  QString recording_path() const override;
  QString recording_problem() const override;
  ui::SessionSettings recorded_settings(const QString& path) override;
  struct TeacherSources;  // what a session's environment offers the teachers (the .cpp)

 private:
  struct Scene;
  // The steps of create(): the environment (and its scene view), the teacher, the recording.
  TeacherSources scoop_environment(const ui::SessionSettings& settings, const std::string& action,
                                   session::SessionParts& parts, session::LoopConfig& loop,
                                   EngineConfig& engine);
  /// `seed`: the session's (the simulated person's noise streams come from it).
  TeacherSources simulated_scoop(std::unique_ptr<scoop::ScoopRobot> robot, std::uint64_t seed,
                                 session::SessionParts& parts);
  TeacherSources linked_scoop(const ui::SessionSettings& settings, scoop::ScoopRobot& robot,
                              session::SessionParts& parts);
  TeacherSources simulated_task(const std::string& task, session::SessionParts& parts);
  std::unique_ptr<session::Teacher> make_teacher(const ui::SessionSettings& settings,
                                                 const std::string& task, const Environment& env,
                                                 const TeacherSources& sources,
                                                 std::shared_ptr<ui::KeyboardInput> keyboard);
  void start_recording(session::TeachingLoop& loop, const ui::SessionSettings& settings,
                       const std::string& action);
  std::unique_ptr<Scene> scene_;
  std::shared_ptr<SessionRecording> recording_;
  std::string resume_path_;
  std::string resume_note_;     // said when the session resumes (what the file did not store)
  ui::EarlierResults earlier_;  // the resumed file's results, read by prepare()
  double scene_fps_ = 30;
  std::weak_ptr<devices::SpaceMouse> session_mouse_;  // the running session's SpaceMouse
  std::function<QString()> robot_home_;  // the running session's robot over the link, if any
};

}  // namespace cubedagger::studio
