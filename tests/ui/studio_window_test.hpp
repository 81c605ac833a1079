#pragma once
// The main window of a studio session on settings in a temporary file (never the user's), as
// the GUI tests that drive whole sessions open it in their init() and close it in cleanup().

#include <QObject>
#include <QSettings>
#include <QTemporaryDir>
#include <memory>

#include "cubedagger/session/teaching_loop.hpp"
#include "cubedagger/ui/main_window.hpp"
#include "studio_factory.hpp"

namespace cubedagger::test {

class StudioWindowTest : public QObject {
 protected:
  // `scene_view` false: no 3-D view (the scene renderer is not started).
  void open_window(bool scene_view = true) {
    store_ = std::make_unique<QSettings>(dir_.filePath("settings.ini"), QSettings::IniFormat);
    factory_ = std::make_unique<studio::StudioFactory>();
    if (!scene_view) factory_->set_scene_fps(0);
    window_ = std::make_unique<ui::MainWindow>(*factory_, *store_);
    window_->resize(1400, 860);
    window_->show();
  }
  void close_window() {
    window_.reset();
    factory_.reset();
    store_.reset();
  }
  std::shared_ptr<const session::Snapshot> snap() const { return window_->loop()->snapshot(); }

  QTemporaryDir dir_;
  std::unique_ptr<QSettings> store_;
  std::unique_ptr<studio::StudioFactory> factory_;
  std::unique_ptr<ui::MainWindow> window_;
};

}  // namespace cubedagger::test
