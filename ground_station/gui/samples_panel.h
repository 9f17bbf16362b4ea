#pragma once

#include <QWidget>

namespace rover::gui {

class CachePanel;
class SampleBook;
class SampleList;

// The samples beside the routines: those designated (to pick one again for a routine) above, the
// cache (fig. 3.24) below.
class SamplesPanel : public QWidget {
  Q_OBJECT

 public:
  explicit SamplesPanel(SampleBook* book, QWidget* parent = nullptr);
  SampleList* list() const { return list_; }
  CachePanel* cache() const { return cache_; }

 private:
  SampleList* list_;
  CachePanel* cache_;
};

}  // namespace rover::gui
