#include "ground_station/gui/samples_panel.h"

#include <QLabel>
#include <QSplitter>
#include <QVBoxLayout>

#include "ground_station/gui/cache_panel.h"
#include "ground_station/gui/sample_list.h"

namespace rover::gui {
namespace {
QWidget* Titled(const QString& title, QWidget* body) {
  auto* box = new QWidget;
  auto* layout = new QVBoxLayout(box);
  layout->setContentsMargins(0, 0, 0, 0);
  layout->setSpacing(1);
  auto* label = new QLabel(title);
  label->setStyleSheet("QLabel { font-weight: bold; padding: 1px 4px; }");
  label->setWordWrap(true);
  layout->addWidget(label);
  layout->addWidget(body, 1);
  return box;
}
}  // namespace

SamplesPanel::SamplesPanel(SampleBook* book, QWidget* parent) : QWidget(parent) {
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(0, 0, 0, 0);
  list_ = new SampleList(book);
  cache_ = new CachePanel(book);
  auto* split = new QSplitter(Qt::Vertical);
  split->addWidget(Titled("Designated samples (click one to pick it)", list_));
  split->addWidget(Titled("Sample cache (fig. 3.24)", cache_));
  split->setStretchFactor(0, 1);
  split->setStretchFactor(1, 1);
  layout->addWidget(split);
}

}  // namespace rover::gui
