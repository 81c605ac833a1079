#include "cubedagger/ui/image_view.hpp"

#include <QMouseEvent>
#include <QPainter>
#include <QWheelEvent>
#include <cmath>

#include "cubedagger/ui/theme.hpp"

namespace cubedagger::ui {

ImageView::ImageView(const QString& title, QWidget* parent) : QWidget(parent), title_(title) {
  setAttribute(Qt::WA_OpaquePaintEvent);
}

void ImageView::set_image(const QImage& image, const QString& caption) {
  // Scale once per new image (not on every paint); smooth scaling only when shrinking a little.
  const QSize fit = image.size().scaled(size() * image.devicePixelRatio(), Qt::KeepAspectRatio);
  image_ = fit.isValid() && fit != image.size() && !fit.isEmpty()
               ? image.scaled(fit, Qt::KeepAspectRatio, Qt::SmoothTransformation)
               : image;
  // Painted in the window's 32-bit format: each paint is then a copy of rows, not a conversion.
  if (image_.format() != QImage::Format_RGB32 &&
      image_.format() != QImage::Format_ARGB32_Premultiplied)
    image_.convertTo(image_.hasAlphaChannel() ? QImage::Format_ARGB32_Premultiplied
                                              : QImage::Format_RGB32);
  caption_ = caption;
  placeholder_.clear();
  update();
}

void ImageView::set_interactive(bool on) {
  interactive_ = on;
  setCursor(on ? Qt::OpenHandCursor : Qt::ArrowCursor);
  setToolTip(on ? tr("Left drag: rotate \u00b7 right drag: move \u00b7 wheel or middle drag: zoom "
                     "\u00b7 double click: reset the view")
                : QString());
}

void ImageView::mousePressEvent(QMouseEvent* e) {
  last_mouse_ = e->position();
  QWidget::mousePressEvent(e);
}

void ImageView::mouseMoveEvent(QMouseEvent* e) {
  if (!interactive_ || e->buttons() == Qt::NoButton) return QWidget::mouseMoveEvent(e);
  const QPointF d = e->position() - last_mouse_;
  last_mouse_ = e->position();
  const double h = std::max(1, height());
  const int action = (e->buttons() & Qt::LeftButton) && !(e->modifiers() & Qt::ShiftModifier) ? 0
                     : (e->buttons() & Qt::MiddleButton)                                      ? 2
                                                                                              : 1;
  emit camera_moved(action, d.x() / h, d.y() / h);
}

void ImageView::mouseDoubleClickEvent(QMouseEvent* e) {
  if (interactive_) emit camera_moved(-1, 0, 0);
  QWidget::mouseDoubleClickEvent(e);
}

void ImageView::wheelEvent(QWheelEvent* e) {
  if (!interactive_) return QWidget::wheelEvent(e);
  emit camera_moved(2, 0, -0.05 * e->angleDelta().y() / 120.0);
}

void ImageView::set_caption(const QString& caption) {
  if (caption == caption_) return;
  caption_ = caption;
  update();
}

void ImageView::set_placeholder(const QString& text) {
  image_ = QImage();
  placeholder_ = text;
  caption_.clear();
  update();
}

void ImageView::changeEvent(QEvent* e) {
  if (e->type() == QEvent::FontChange) {
    title_size_ = QSizeF();
    measured_caption_.clear();
  }
  QWidget::changeEvent(e);
}

void ImageView::paintEvent(QPaintEvent*) {
  QPainter p(this);
  const QColor background(0x1C, 0x1E, 0x22);
  const QRectF r = rect();
  if (!image_.isNull()) {
    const QSizeF s = QSizeF(image_.size()).scaled(r.size(), Qt::KeepAspectRatio);
    // Whole pixels, so that the fills below meet the image's edges.
    const QRectF target(std::round(r.center().x() - s.width() / 2),
                        std::round(r.center().y() - s.height() / 2), std::round(s.width()),
                        std::round(s.height()));
    // The background only around the image.
    p.fillRect(QRectF(0, 0, r.width(), target.top()), background);
    p.fillRect(QRectF(0, target.bottom(), r.width(), r.height() - target.bottom()), background);
    p.fillRect(QRectF(0, target.top(), target.left(), target.height()), background);
    p.fillRect(QRectF(target.right(), target.top(), r.width() - target.right(), target.height()),
               background);
    if (target.size().toSize() == image_.size()) {
      p.drawImage(target.topLeft(), image_);
    } else {
      p.drawImage(target, image_);
    }
  } else {
    p.fillRect(r, background);
    p.setPen(QColor(0xB0, 0xB4, 0xBA));
    p.drawText(r.adjusted(12, 12, -12, -12), Qt::AlignCenter | Qt::TextWordWrap, placeholder_);
  }
  // Title and caption on translucent strips.
  QFont f = font();
  f.setBold(true);
  p.setFont(f);
  if (title_size_.isEmpty()) {
    const QFontMetricsF fm(f);
    title_size_ = QSizeF(fm.horizontalAdvance(title_) + 16, fm.height() + 6);
  }
  const QRectF strip(QPointF(0, 0), title_size_);
  p.fillRect(strip, QColor(0, 0, 0, 140));
  p.setPen(Qt::white);
  p.drawText(strip, Qt::AlignCenter, title_);
  if (!caption_.isEmpty()) {
    p.setFont(font());
    const QFontMetricsF cm(font());
    if (caption_ != measured_caption_) {
      measured_caption_ = caption_;
      caption_width_ = cm.horizontalAdvance(caption_) + 16;
    }
    const double w = caption_width_;
    const QRectF cap(r.width() - w, r.height() - cm.height() - 6, w, cm.height() + 6);
    p.fillRect(cap, QColor(0, 0, 0, 140));
    p.drawText(cap, Qt::AlignCenter, caption_);
  }
}

}  // namespace cubedagger::ui
