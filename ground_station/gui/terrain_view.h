#pragma once

#include <QWidget>

#include <vtkSmartPointer.h>

#include "common/geometry/pose2.h"
#include "proto/imagery.pb.h"
#include "proto/manipulation.pb.h"

class QVTKOpenGLNativeWidget;
class vtkActor;
class vtkGenericOpenGLRenderWindow;
class vtkRenderer;

namespace rover::gui {

// The 3D view: a VTK scene with the yard floor, the rover and its arm, the latest terrain mesh and
// the world map, each as the rover sends it.
class TerrainView : public QWidget {
  Q_OBJECT

 public:
  explicit TerrainView(QWidget* parent = nullptr);
  ~TerrainView() override;

  void SetYardSize(double size_x_m, double size_y_m);
  void SetRoverPose(const Pose2& pose);
  // The latest terrain map as a mesh coloured by height, placed in the yard by its pose estimate.
  void SetTerrainMap(const proto::TerrainMapData& map);
  // The world map so far, as points coloured by height.
  void SetWorldMap(const proto::WorldMapData& map);
  // MicroArm-I as its telemetry reports it: links through the frame origins, the active tool's
  // point as a ball, drawn on the rover (it moves with SetRoverPose).
  void SetArm(const proto::ArmTelemetry& arm);
  std::size_t arm_links() const { return arm_links_; }
  std::size_t mesh_triangles() const { return mesh_triangles_; }
  std::size_t world_points() const { return world_points_; }
  vtkRenderer* renderer() const;

 private:
  void Render();

  QVTKOpenGLNativeWidget* vtk_widget_;
  vtkSmartPointer<vtkGenericOpenGLRenderWindow> window_;
  vtkSmartPointer<vtkRenderer> renderer_;
  vtkSmartPointer<vtkActor> floor_;
  vtkSmartPointer<vtkActor> rover_;
  vtkSmartPointer<vtkActor> mesh_;
  vtkSmartPointer<vtkActor> world_;
  vtkSmartPointer<vtkActor> arm_;
  vtkSmartPointer<vtkActor> tool_;
  std::size_t arm_links_ = 0;
  std::size_t mesh_triangles_ = 0;
  std::size_t world_points_ = 0;
};

}  // namespace rover::gui
