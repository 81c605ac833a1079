#pragma once
// A camera feed or a rendered scene: the newest image scaled to fit with its aspect ratio, a
// title and a caption (frame rate), or a placeholder that says why there is no image.

#include <QImage>
#include <QWidget>

namespace cubedagger::ui {

class ImageView : public QWidget {
  Q_OBJECT
 public:
  explicit ImageView(const QString& title, QWidget* parent = nullptr);
  void set_image(const QImage& image, const QString& caption = {});
  void set_placeholder(const QString& text);
  /// Replace the caption of the image shown (redraws only when it changed).
  void set_caption(const QString& caption);
  QString caption() const { return caption_; }
  QString placeholder() const { return placeholder_; }
  bool has_image() const { return !image_.isNull(); }
  QSize sizeHint() const override { return {360, 270}; }
  QSize minimumSizeHint() const override { return {200, 150}; }
  /// Turn mouse control on: drags and the wheel are reported by camera_moved().
  void set_interactive(bool on);

 signals:
  /// action 0: rotate (left button), 1: move (right button), 2: zoom (middle button, wheel);
  /// dx, dy as fractions of the view's height. action -1: reset (double click).
  void camera_moved(int action, double dx, double dy);

 protected:
  void paintEvent(QPaintEvent*) override;
  void changeEvent(QEvent* e) override;
  void mousePressEvent(QMouseEvent* e) override;
  void mouseMoveEvent(QMouseEvent* e) override;
  void mouseDoubleClickEvent(QMouseEvent* e) override;
  void wheelEvent(QWheelEvent* e) override;

 private:
  bool interactive_ = false;
  QPointF last_mouse_;
  QString title_, caption_, placeholder_;
  QSizeF title_size_;         // of the title's strip, measured once
  QString measured_caption_;  // the caption whose width caption_width_ is
  double caption_width_ = 0;
  QImage image_;
};

}  // namespace cubedagger::ui
