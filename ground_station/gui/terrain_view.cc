#include "ground_station/gui/terrain_view.h"

#include <cmath>

#include <QVBoxLayout>
#include <QVTKOpenGLNativeWidget.h>
#include <vtkActor.h>
#include <vtkCellArray.h>
#include <vtkFloatArray.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkVertexGlyphFilter.h>
#include <vtkCamera.h>
#include <vtkCubeSource.h>
#include <vtkGenericOpenGLRenderWindow.h>
#include <vtkPlaneSource.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderer.h>
#include <vtkSphereSource.h>
#include <vtkTubeFilter.h>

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

  mesh_ = vtkSmartPointer<vtkActor>::New();
  mesh_->VisibilityOff();
  renderer_->AddActor(mesh_);
  world_ = vtkSmartPointer<vtkActor>::New();
  world_->GetProperty()->SetPointSize(2);
  world_->VisibilityOff();
  renderer_->AddActor(world_);
  arm_ = vtkSmartPointer<vtkActor>::New();
  arm_->GetProperty()->SetColor(0.95, 0.75, 0.2);
  arm_->VisibilityOff();
  renderer_->AddActor(arm_);
  tool_ = vtkSmartPointer<vtkActor>::New();
  tool_->GetProperty()->SetColor(0.9, 0.25, 0.2);
  tool_->VisibilityOff();
  renderer_->AddActor(tool_);
  SetYardSize(6.0, 6.0);
}

namespace {
// Rover-frame points of a map carried into the yard by the 2-D pose estimate.
vtkSmartPointer<vtkPoints> ToWorld(const google::protobuf::RepeatedField<float>& xyz, const proto::Pose2D& pose,
                                   vtkFloatArray* heights) {
  auto points = vtkSmartPointer<vtkPoints>::New();
  const double c = std::cos(pose.yaw_rad()), s = std::sin(pose.yaw_rad());
  for (int i = 0; i + 2 < xyz.size(); i += 3) {
    const double x = pose.x_m() + c * xyz[i] - s * xyz[i + 1];
    const double y = pose.y_m() + s * xyz[i] + c * xyz[i + 1];
    points->InsertNextPoint(x, y, xyz[i + 2]);
    heights->InsertNextValue(xyz[i + 2]);
  }
  return points;
}

vtkSmartPointer<vtkPolyDataMapper> HeightMapper(vtkPolyData* data, vtkFloatArray* heights) {
  auto mapper = vtkSmartPointer<vtkPolyDataMapper>::New();
  mapper->SetInputData(data);
  double range[2] = {0.0, 0.2};
  heights->GetRange(range);
  mapper->SetScalarRange(range[0], std::max(range[1], range[0] + 0.05));
  mapper->ScalarVisibilityOn();
  return mapper;
}
}  // namespace

void TerrainView::SetTerrainMap(const proto::TerrainMapData& map) {
  auto heights = vtkSmartPointer<vtkFloatArray>::New();
  heights->SetName("height_m");
  auto points = ToWorld(map.points_xyz_m(), map.estimate(), heights);
  auto cells = vtkSmartPointer<vtkCellArray>::New();
  const vtkIdType n = points->GetNumberOfPoints();
  mesh_triangles_ = 0;
  for (int i = 0; i + 2 < map.triangles_size(); i += 3) {
    const vtkIdType ids[3] = {map.triangles(i), map.triangles(i + 1), map.triangles(i + 2)};
    if (ids[0] >= n || ids[1] >= n || ids[2] >= n) continue;  // a malformed map: skip, never crash
    cells->InsertNextCell(3, ids);
    ++mesh_triangles_;
  }
  auto data = vtkSmartPointer<vtkPolyData>::New();
  data->SetPoints(points);
  data->SetPolys(cells);
  data->GetPointData()->SetScalars(heights);
  mesh_->SetMapper(HeightMapper(data, heights));
  mesh_->SetVisibility(mesh_triangles_ > 0);
  Render();
}

void TerrainView::SetWorldMap(const proto::WorldMapData& map) {
  auto heights = vtkSmartPointer<vtkFloatArray>::New();
  proto::Pose2D origin;  // already in the world frame
  auto points = ToWorld(map.points_xyz_m(), origin, heights);
  auto data = vtkSmartPointer<vtkPolyData>::New();
  data->SetPoints(points);
  data->GetPointData()->SetScalars(heights);
  auto vertices = vtkSmartPointer<vtkVertexGlyphFilter>::New();
  vertices->SetInputData(data);
  vertices->Update();
  world_->SetMapper(HeightMapper(vertices->GetOutput(), heights));
  world_points_ = static_cast<std::size_t>(points->GetNumberOfPoints());
  world_->SetVisibility(world_points_ > 0);
  Render();
}

void TerrainView::SetArm(const proto::ArmTelemetry& arm) {
  // Rover-frame geometry; the actors share the rover body's placement.
  auto points = vtkSmartPointer<vtkPoints>::New();
  for (const proto::Point3& p : arm.frames_rover_m()) {
    if (!std::isfinite(p.x_m()) || !std::isfinite(p.y_m()) || !std::isfinite(p.z_m())) continue;
    points->InsertNextPoint(p.x_m(), p.y_m(), p.z_m());
  }
  const vtkIdType n = points->GetNumberOfPoints();
  arm_links_ = n > 1 ? static_cast<std::size_t>(n - 1) : 0;
  if (arm_links_ > 0) {
    auto line = vtkSmartPointer<vtkCellArray>::New();
    line->InsertNextCell(n);
    for (vtkIdType i = 0; i < n; ++i) line->InsertCellPoint(i);
    auto data = vtkSmartPointer<vtkPolyData>::New();
    data->SetPoints(points);
    data->SetLines(line);
    vtkNew<vtkTubeFilter> tube;
    tube->SetInputData(data);
    tube->SetRadius(0.012);  // thick enough to see from the default viewpoint
    tube->SetNumberOfSides(8);
    vtkNew<vtkPolyDataMapper> mapper;
    mapper->SetInputConnection(tube->GetOutputPort());
    arm_->SetMapper(mapper);
  }
  arm_->SetVisibility(arm_links_ > 0);
  const proto::Point3& t = arm.tool_rover_m();
  const bool tool_known = arm.has_tool_rover_m() && std::isfinite(t.x_m()) && std::isfinite(t.y_m()) && std::isfinite(t.z_m());
  if (tool_known) {
    vtkNew<vtkSphereSource> ball;
    ball->SetCenter(t.x_m(), t.y_m(), t.z_m());
    ball->SetRadius(0.015);
    vtkNew<vtkPolyDataMapper> mapper;
    mapper->SetInputConnection(ball->GetOutputPort());
    tool_->SetMapper(mapper);
  }
  tool_->SetVisibility(tool_known && arm_links_ > 0);
  Render();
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
  for (vtkActor* on_rover : {arm_.Get(), tool_.Get()}) {
    on_rover->SetPosition(pose.x_m, pose.y_m, 0);
    on_rover->SetOrientation(0, 0, RadToDeg(pose.yaw_rad));
  }
  Render();
}

void TerrainView::Render() {
  if (isVisible()) window_->Render();
}

}  // namespace rover::gui
