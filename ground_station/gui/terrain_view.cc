#include "ground_station/gui/terrain_view.h"

#include <QVBoxLayout>
#include <QVTKOpenGLNativeWidget.h>
#include <vtkActor.h>
#include <vtkCamera.h>
#include <vtkCubeSource.h>
#include <vtkGenericOpenGLRenderWindow.h>
#include <vtkPlaneSource.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderer.h>

namespace rover::gui {

TerrainView::TerrainView(QWidget* parent) : QWidget(parent) {
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(0, 0, 0, 0);
  vtk_widget_ = new QVTKOpenGLNativeWidget(this);
  window_ = vtkSmartPointer<vtkGenericOpenGLRenderWindow>::New();
  vtk_widget_->setRenderWindow(window_);
  renderer_ = vtkSmartPointer<vtkRenderer>::New();
  renderer_->SetBackground(0.12, 0.12, 0.16);
  renderer_->SetBackground2(0.32, 0.30, 0.36);
  renderer_->GradientBackgroundOn();
  window_->AddRenderer(renderer_);
  layout->addWidget(vtk_widget_);

  floor_ = vtkSmartPointer<vtkActor>::New();
  floor_->GetProperty()->SetColor(0.69, 0.55, 0.43);
  floor_->GetProperty()->SetRepresentationToWireframe();
  floor_->GetProperty()->SetOpacity(0.6);
  renderer_->AddActor(floor_);

  vtkNew<vtkCubeSource> body;
  body->SetXLength(0.6);
  body->SetYLength(0.45);
  body->SetZLength(0.25);
  body->SetCenter(0, 0, 0.2);
  vtkNew<vtkPolyDataMapper> body_mapper;
  body_mapper->SetInputConnection(body->GetOutputPort());
  rover_ = vtkSmartPointer<vtkActor>::New();
  rover_->SetMapper(body_mapper);
  rover_->GetProperty()->SetColor(0.85, 0.85, 0.9);
  renderer_->AddActor(rover_);
  SetYardSize(6.0, 6.0);
}

TerrainView::~TerrainView() = default;

vtkRenderer* TerrainView::renderer() const { return renderer_; }

void TerrainView::SetYardSize(double size_x_m, double size_y_m) {
  vtkNew<vtkPlaneSource> plane;
  plane->SetOrigin(0, 0, 0);
  plane->SetPoint1(size_x_m, 0, 0);
  plane->SetPoint2(0, size_y_m, 0);
  plane->SetResolution(static_cast<int>(size_x_m * 2), static_cast<int>(size_y_m * 2));
  vtkNew<vtkPolyDataMapper> mapper;
  mapper->SetInputConnection(plane->GetOutputPort());
  floor_->SetMapper(mapper);
  vtkCamera* camera = renderer_->GetActiveCamera();
  camera->SetFocalPoint(size_x_m / 2, size_y_m / 2, 0);
  camera->SetPosition(size_x_m / 2, -size_y_m * 0.6, size_y_m * 0.9);
  camera->SetViewUp(0, 0, 1);
  renderer_->ResetCameraClippingRange();
  Render();
}

void TerrainView::SetRoverPose(const Pose2& pose) {
  rover_->SetPosition(pose.x_m, pose.y_m, 0);
  rover_->SetOrientation(0, 0, RadToDeg(pose.yaw_rad));
  Render();
}

void TerrainView::Render() {
  if (isVisible()) window_->Render();
}

}  // namespace rover::gui
