#pragma once

#include <QWidget>

class QTableWidget;

namespace rover::gui {

class SampleBook;

// Every sample designated and not yet cached (clicked in the images or found by segmentation),
// with where it lies, its size, signature and interest. Clicking a row picks it for the arm's
// routines again (`samplePicked`); the picked one is highlighted.
class SampleList : public QWidget {
  Q_OBJECT

 public:
  explicit SampleList(SampleBook* book, QWidget* parent = nullptr);
  int row_count() const;
  quint32 IdAt(int row) const;
  // Clicks the row of sample `id`, as the operator would; false when it is not listed.
  bool Pick(quint32 id);
  quint32 picked() const { return picked_; }

  enum Column { kSample, kWhere, kSize, kSignature, kInterest, kSeen, kColumns };

 public slots:
  void Refresh();
  // Highlights `id` as the sample the routines work on (from a designation or a pick).
  void SetPicked(quint32 id);

 signals:
  void samplePicked(quint32 id);

 private:
  SampleBook* book_;
  QTableWidget* table_;
  quint32 picked_ = 0;
};

}  // namespace rover::gui
