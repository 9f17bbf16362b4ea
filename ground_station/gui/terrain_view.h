#pragma once

#include <QWidget>

#include <vtkSmartPointer.h>

#include "common/geometry/pose2.h"

class QVTKOpenGLNativeWidget;
class vtkActor;
class vtkGenericOpenGLRenderWindow;
class vtkRenderer;

namespace rover::gui {

// The 3D view: a VTK scene with the yard floor and the rover. Terrain meshes and the arm join
// it as the rover starts sending them.
class TerrainView : public QWidget {
  Q_OBJECT

 public:
  explicit TerrainView(QWidget* parent = nullptr);
  ~TerrainView() override;

  void SetYardSize(double size_x_m, double size_y_m);
  void SetRoverPose(const Pose2& pose);
  vtkRenderer* renderer() const;

 private:
  void Render();

  QVTKOpenGLNativeWidget* vtk_widget_;
  vtkSmartPointer<vtkGenericOpenGLRenderWindow> window_;
  vtkSmartPointer<vtkRenderer> renderer_;
  vtkSmartPointer<vtkActor> floor_;
  vtkSmartPointer<vtkActor> rover_;
};

}  // namespace rover::gui
