#pragma once
// The SpaceMouse settings screen: the axis mapping, signs, scale and rate-control speed per
// output axis, the full scale, the dead zone and the deadman button, edited and saved to the
// settings file the studio's `spacemouse` teacher and the monitor tool read
// (devices::default_spacemouse_config_path(), format in docs/devices.md). A live preview shows
// the six axes as the edited settings shape them while the puck moves, and the buttons.

#include <QDialog>
#include <QTimer>
#include <array>
#include <cstdint>
#include <functional>

#include "cubedagger/devices/spacemouse.hpp"
#include "cubedagger/devices/status.hpp"

class QCheckBox;
class QComboBox;
class QDialogButtonBox;
class QDoubleSpinBox;
class QGroupBox;
class QLabel;

namespace cubedagger::ui {

class AxesView;

/// What the preview reads: the device's raw counts (before any shaping) and its buttons.
struct RawSpaceMouseInput {
  bool connected = false;
  std::array<int, 6> raw{};
  std::uint32_t buttons = 0;
  devices::DeviceStatus status;
};

class SpaceMouseDialog final : public QDialog {
  Q_OBJECT
 public:
  /// `path` is the settings file (read now; a missing file gives the defaults, a malformed one
  /// the defaults and a warning naming the line, the file untouched until Save). `source` is
  /// polled at 30 Hz for the preview (empty: no preview).
  SpaceMouseDialog(QString path, std::function<RawSpaceMouseInput()> source,
                   QWidget* parent = nullptr);

  /// The settings as the fields say now.
  devices::SpaceMouseConfig config() const;
  void set_config(const devices::SpaceMouseConfig& config);
  /// Check and write the file (atomically). False with the reason in `error`, the file untouched.
  bool save(QString* error);
  /// The preview's last shaped state (what a teacher would read with these settings).
  const devices::InputState& preview() const { return preview_; }
  QString path() const { return path_; }
  /// Read the source and redraw the preview now (the timer does it at 30 Hz).
  void refresh_preview();

 signals:
  /// Emitted after a successful save.
  void saved(const cubedagger::devices::SpaceMouseConfig& config);

 private:
  // The dialog's parts, built in the order they show (and are reached by Tab).
  QGroupBox* axes_group();
  QGroupBox* device_group();
  QGroupBox* preview_group();
  QDialogButtonBox* button_box();
  void read_file();

  QString path_;
  std::function<RawSpaceMouseInput()> source_;
  std::array<QComboBox*, 6> axis_{};
  std::array<QCheckBox*, 6> invert_{};
  std::array<QDoubleSpinBox*, 6> scale_{}, speed_{};
  QDoubleSpinBox* full_scale_ = nullptr;
  QDoubleSpinBox* dead_zone_ = nullptr;
  QComboBox* deadman_ = nullptr;
  ui::AxesView* axes_ = nullptr;
  QLabel* raw_ = nullptr;
  QLabel* status_ = nullptr;
  QLabel* message_ = nullptr;
  QTimer timer_;
  devices::InputState preview_;
};

}  // namespace cubedagger::ui
