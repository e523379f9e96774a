#include "egowam/sim/world.h"

#include <Eigen/Geometry>
#include <cmath>

#include "egowam/core/error.h"

namespace egowam::sim {
namespace {

Eigen::Matrix3d mat3(const mjtNum* m) {
  Eigen::Matrix3d R;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R(r, c) = m[3 * r + c];
  return R;
}

}  // namespace

Eigen::Matrix4d make_pose(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.block<3, 3>(0, 0) = R;
  T.block<3, 1>(0, 3) = t;
  return T;
}

Eigen::Matrix4d look_at(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, double roll) {
  const Eigen::Vector3d forward = (target - eye).normalized();
  Eigen::Vector3d right = forward.cross(Eigen::Vector3d::UnitZ());
  if (right.norm() < 1e-6) right = Eigen::Vector3d::UnitY();
  right.normalize();
  const Eigen::Vector3d up = right.cross(forward);
  Eigen::Matrix3d R;
  R.col(0) = right;
  R.col(1) = up;
  R.col(2) = -forward;
  R = R * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return make_pose(R, eye);
}

World::World(SceneSpec spec) : spec_(std::move(spec)) {
  model_ = load_model_from_xml(build_mjcf(spec_), "scene '" + spec_.name + "'");
  data_ = make_data(model_.get());
  // Robot joints (arm and jaws) are gravity compensated.
  if (spec_.embodiment == "robot") {
    for (int j = 0; j < model_->njnt; ++j) {
      const char* name = mj_id2name(model_.get(), mjOBJ_JOINT, j);
      std::string n = name ? name : "";
      if (n.rfind("left_", 0) == 0 || n.rfind("right_", 0) == 0) compensated_dofs_.push_back(model_->jnt_dofadr[j]);
    }
  }
  mj_forward(model_.get(), data_.get());
}

Renderer& World::renderer() {
  if (!renderer_) renderer_ = std::make_unique<Renderer>(model(), spec_.image_max, spec_.image_max);
  return *renderer_;
}

Eigen::Matrix4d World::body_pose(int body) const {
  return make_pose(mat3(data_->xmat + 9 * body), Eigen::Vector3d(data_->xpos[3 * body], data_->xpos[3 * body + 1],
                                                                 data_->xpos[3 * body + 2]));
}

Eigen::Matrix4d World::site_pose(int site) const {
  return make_pose(mat3(data_->site_xmat + 9 * site),
                   Eigen::Vector3d(data_->site_xpos[3 * site], data_->site_xpos[3 * site + 1], data_->site_xpos[3 * site + 2]));
}

Eigen::Matrix4d World::camera_pose(int camera) const {
  Eigen::Matrix3d R = mat3(data_->cam_xmat + 9 * camera);
  // MuJoCo camera: x right, y up, looks along -z. OpenCV: y down, z forward.
  R.col(1) = -R.col(1);
  R.col(2) = -R.col(2);
  return make_pose(R, Eigen::Vector3d(data_->cam_xpos[3 * camera], data_->cam_xpos[3 * camera + 1],
                                      data_->cam_xpos[3 * camera + 2]));
}

Eigen::Matrix3d World::intrinsics(int camera, int width, int height) const {
  const double fovy = model_->cam_fovy[camera] * M_PI / 180.0;
  const double f = 0.5 * height / std::tan(0.5 * fovy);
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  K(0, 0) = f;
  K(1, 1) = f;
  K(0, 2) = 0.5 * width;
  K(1, 2) = 0.5 * height;
  return K;
}

void World::set_mocap(int body, const Eigen::Matrix4d& T) {
  const int m = model_->body_mocapid[body];
  check(m >= 0, "sim: body '", mj_id2name(model(), mjOBJ_BODY, body), "' is not a mocap body");
  Eigen::Quaterniond q(Eigen::Matrix3d(T.block<3, 3>(0, 0)));  // MuJoCo stores wxyz
  for (int i = 0; i < 3; ++i) data_->mocap_pos[3 * m + i] = T(i, 3);
  data_->mocap_quat[4 * m + 0] = q.w();
  data_->mocap_quat[4 * m + 1] = q.x();
  data_->mocap_quat[4 * m + 2] = q.y();
  data_->mocap_quat[4 * m + 3] = q.z();
}

void World::forward() { mj_forward(model_.get(), data_.get()); }

void World::step(int n) {
  for (int i = 0; i < n && !unstable(); ++i) {
    mj_step1(model_.get(), data_.get());
    for (int dof : compensated_dofs_) data_->qfrc_applied[dof] = data_->qfrc_bias[dof];
    mj_step2(model_.get(), data_.get());
  }
}

int World::substeps_per_frame(double fps) const {
  return std::max(1, static_cast<int>(std::lround(1.0 / (fps * model_->opt.timestep))));
}

bool World::in_contact(int body_a, const std::string& prefix) const {
  for (int c = 0; c < data_->ncon; ++c) {
    const mjContact& con = data_->contact[c];
    const int b1 = model_->geom_bodyid[con.geom1], b2 = model_->geom_bodyid[con.geom2];
    int other = b1 == body_a ? b2 : b2 == body_a ? b1 : -1;
    if (other < 0) continue;
    const char* name = mj_id2name(model(), mjOBJ_BODY, other);
    if (name && std::string(name).rfind(prefix, 0) == 0) return true;
  }
  return false;
}

}  // namespace egowam::sim
