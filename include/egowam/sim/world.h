#pragma once
// One simulated scene: the compiled model, its state, a renderer, and pose accessors.
//
// Camera poses are returned in the OpenCV convention (x right, y down, z along the optical
// axis), the convention of K and of the episode store; MuJoCo's own cameras look along -z.
#include <Eigen/Core>

#include <memory>
#include <string>
#include <vector>

#include "egowam/sim/mujoco_handle.h"
#include "egowam/sim/renderer.h"
#include "egowam/sim/scene.h"

namespace egowam::sim {

class World {
 public:
  explicit World(SceneSpec spec);

  const SceneSpec& spec() const { return spec_; }
  const mjModel* model() const { return model_.get(); }
  mjData* data() { return data_.get(); }
  const mjData* data() const { return data_.get(); }
  Renderer& renderer();

  int body(const std::string& name) const { return require_id(model(), mjOBJ_BODY, name); }
  int site(const std::string& name) const { return require_id(model(), mjOBJ_SITE, name); }
  int camera(const std::string& name) const { return require_id(model(), mjOBJ_CAMERA, name); }
  int joint(const std::string& name) const { return require_id(model(), mjOBJ_JOINT, name); }
  int actuator(const std::string& name) const { return require_id(model(), mjOBJ_ACTUATOR, name); }

  /// T_world_body / T_world_site from the current kinematics.
  Eigen::Matrix4d body_pose(int body) const;
  Eigen::Matrix4d site_pose(int site) const;
  /// T_world_cam, OpenCV convention.
  Eigen::Matrix4d camera_pose(int camera) const;
  /// Pinhole intrinsics of `camera` rendered at width x height (square pixels, centred).
  Eigen::Matrix3d intrinsics(int camera, int width, int height) const;
  /// Sets a mocap body's target pose (position + orientation of T_world_body).
  void set_mocap(int body, const Eigen::Matrix4d& T_world_body);

  /// Recomputes derived quantities (kinematics, contacts) for the current state.
  void forward();
  /// Advances physics by `n` steps. Robot degrees of freedom get their bias forces
  /// (gravity, Coriolis) fed forward each step, as a gravity-compensated arm does. Stops once
  /// the physics is unstable.
  void step(int n);
  /// Whether MuJoCo met a NaN, infinite or huge position, velocity or acceleration since this
  /// world was made, or ran out of constraint or contact slots (kSceneConstraints). It then
  /// resets the state to the model's defaults itself, or drops constraints (and warns, one line
  /// of our log), so nothing after it is this episode's physics: an episode ends there, as a
  /// failure.
  bool unstable() const {
    // A full constraint or contact buffer drops constraints: other physics, ended like a reset.
    return data_->warning[mjWARN_BADQACC].number + data_->warning[mjWARN_BADQVEL].number +
               data_->warning[mjWARN_BADQPOS].number + data_->warning[mjWARN_CNSTRFULL].number +
               data_->warning[mjWARN_CONTACTFULL].number > 0;
  }
  /// The most constraints and stack values any step so far needed (mjData::maxuse_*).
  int max_constraints_used() const { return data_->maxuse_efc; }
  int max_stack_used() const { return data_->maxuse_stack; }
  double time() const { return data_->time; }
  /// Physics steps per 30 Hz control step.
  int substeps_per_frame(double fps) const;

  /// Whether any geom of body `a` touches any geom of a body whose name starts with `prefix`.
  bool in_contact(int body_a, const std::string& prefix) const;

 private:
  SceneSpec spec_;
  ModelPtr model_;
  DataPtr data_;
  std::unique_ptr<Renderer> renderer_;
  std::vector<int> compensated_dofs_;
};

/// A MuJoCo camera/head frame at `eye` looking at `target` (-z forward, y up), rolled by
/// `roll` radians about the viewing axis. Returned as T_world_head.
Eigen::Matrix4d look_at(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, double roll = 0.0);

/// 4x4 from rotation and translation.
Eigen::Matrix4d make_pose(const Eigen::Matrix3d& R, const Eigen::Vector3d& t);

}  // namespace egowam::sim
