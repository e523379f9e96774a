#include "egowam/sim/scene.h"

#include <cmath>
#include <sstream>

#include "egowam/core/error.h"

namespace egowam::sim {
namespace {

std::string v3(const Eigen::Vector3d& v) {
  std::ostringstream out;
  out << v.x() << " " << v.y() << " " << v.z();
  return out.str();
}
std::string v4(const Eigen::Vector4d& v) {
  std::ostringstream out;
  out << v[0] << " " << v[1] << " " << v[2] << " " << v[3];
  return out.str();
}
std::string size_of(const ObjectSpec& o) {
  std::ostringstream out;
  if (o.shape == "cylinder") out << o.size[0] << " " << o.size[1];
  else if (o.shape == "sphere") out << o.size[0];
  else out << v3(o.size);
  return out.str();
}

// One 6-DoF arm from the ARX5 kinematic table (../shared/reference/arx5_kinematics.md):
// joint origins in the parent link's frame, rpy (-3.1416, 0, 0) as the table gives it.
void write_arm(std::ostringstream& x, const std::string& side, double y) {
  const std::string p = side + "_";
  x << "<body name='" << p << "base' pos='0 " << y << " " << kArmBaseZ << "'>\n"
    << " <geom class='arm' type='cylinder' size='0.045 0.03' pos='0 0 0.03' rgba='0.2 0.2 0.22 1'/>\n"
    << " <body name='" << p << "link1' pos='0 0 0.0603'>\n"
    << "  <joint name='" << p << "j1' axis='0 0 1' range='-3.1416 3.1416'/>\n"
    << "  <geom class='arm' type='capsule' fromto='0 0 0 0.02 0 0.04' size='0.03' mass='0.064'/>\n"
    << "  <body name='" << p << "link2' pos='0.02 0 0.0402'>\n"
    << "   <joint name='" << p << "j2' axis='0 1 0' range='0 3.14'/>\n"
    << "   <geom class='arm' type='capsule' fromto='0 0 0 -0.264 0 0' size='0.025' mass='1.165'/>\n"
    << "   <body name='" << p << "link3' pos='-0.264 0 0' euler='-3.1416 0 0'>\n"
    << "    <joint name='" << p << "j3' axis='0 1 0' range='0 3.14'/>\n"
    << "    <geom class='arm' type='capsule' fromto='0 0 0 0.245 0 -0.056' size='0.022' mass='0.546'/>\n"
    << "    <body name='" << p << "link4' pos='0.245 0 -0.056'>\n"
    << "     <joint name='" << p << "j4' axis='0 1 0' range='-1.5708 1.5708'/>\n"
    << "     <geom class='arm' type='capsule' fromto='0 0 0 0.06575 -0.001 -0.0825' size='0.02' mass='0.081'/>\n"
    << "     <body name='" << p << "link5' pos='0.06575 -0.001 -0.0825'>\n"
    << "      <joint name='" << p << "j5' axis='0 0 1' range='-1.67 1.67'/>\n"
    << "      <geom class='arm' type='capsule' fromto='0 0 0 0.02845 0 0.0825' size='0.02' mass='0.655'/>\n"
    << "      <body name='" << p << "link6' pos='0.02845 0 0.0825' euler='-3.1416 0 0'>\n"
    << "       <joint name='" << p << "j6' axis='1 0 0' range='-1.57 1.57'/>\n"
    << "       <geom class='arm' type='cylinder' fromto='0 0 0 0.06 0 0' size='0.025' mass='0.4'/>\n"
    << "       <geom class='grip' type='box' pos='0.085 0 0' size='0.012 0.055 0.02' mass='0.18' rgba='0.15 0.15 0.15 1'/>\n"
    << "       <site name='" << p << "ee' pos='0.145 0 0' size='0.005' rgba='1 0 0 0'/>\n"
    << "       <camera name='wrist_" << side << "' pos='0.04 0 0.06' xyaxes='0 -1 0 0.3 0 1' fovy='80'/>\n";
  // Parallel jaws close along link6's y axis; slide q = distance of each jaw face from the centre.
  for (int s = 0; s < 2; ++s) {
    const char* tag = s == 0 ? "a" : "b";
    const double sign = s == 0 ? 1.0 : -1.0;
    x << "       <body name='" << p << "jaw_" << tag << "' pos='0 0 0'>\n"
      << "        <joint name='" << p << "jaw_" << tag << "' type='slide' axis='0 " << sign
      << " 0' range='0 " << kJawOpenMax << "' damping='5' armature='0.01'/>\n"
      << "        <geom class='grip' type='box' pos='0.14 " << sign * 0.007 << " 0' size='0.03 0.007 0.012' mass='0.03' rgba='0.75 0.75 0.78 1'/>\n"
      << "       </body>\n";
  }
  x << "      </body>\n     </body>\n    </body>\n   </body>\n  </body>\n </body>\n</body>\n";
}

// A free hand of another morphology: a palm with three fingers at its distal edge and an
// opposing thumb at its proximal edge, all curling towards the palm side (+z of the hand).
// Hand frame: x along the fingers, z out of the palm. Driven by a soft weld to a mocap body.
// The palm is 5 cm wide across the fingers (y): holding an object at the robot's lowest grasp
// height (3 cm up, the fingers stacked vertically) its lower edge stays 5 mm off the table.
void write_hand(std::ostringstream& x, const std::string& side, const Eigen::Vector3d& pos) {
  const std::string p = "hand_" + side;
  x << "<body name='" << p << "_target' mocap='true' pos='" << v3(pos) << "'/>\n"
    << "<body name='" << p << "' pos='" << v3(pos) << "'>\n"
    << " <freejoint name='" << p << "_free'/>\n"
    << " <geom class='skin' type='box' size='0.045 0.025 0.011' mass='0.35'/>\n"
    << " <site name='" << p << "_frame' size='0.005' rgba='0 0 0 0'/>\n";
  const double finger_y[3] = {-0.016, 0.0, 0.016};
  for (int f = 0; f < 4; ++f) {
    const bool thumb = f == 3;
    const double dir = thumb ? -1.0 : 1.0;
    const std::string n = p + (thumb ? "_thumb" : "_f" + std::to_string(f));
    const double y = thumb ? 0.0 : finger_y[f];
    const double r = thumb ? 0.012 : 0.009;
    x << " <body name='" << n << "' pos='" << dir * 0.045 << " " << y << " 0'>\n"
      << "  <joint name='" << n << "_a' class='finger' axis='0 " << -dir << " 0'/>\n"
      << "  <geom class='skin' type='capsule' fromto='0 0 0 " << dir * 0.034 << " 0 0' size='" << r << "'/>\n"
      << "  <body name='" << n << "_d' pos='" << dir * 0.034 << " 0 0'>\n"
      << "   <joint name='" << n << "_b' class='finger' axis='0 " << -dir << " 0'/>\n"
      << "   <geom class='skin' type='capsule' fromto='0 0 0 " << dir * 0.028 << " 0 0' size='" << r * 0.9 << "'/>\n"
      << "   <site name='" << n << "_tip' pos='" << dir * 0.028 << " 0 0' size='0.004' rgba='0 0 0 0'/>\n"
      << "  </body>\n </body>\n";
  }
  x << "</body>\n";
}

}  // namespace

double uniform(std::mt19937_64& rng, double lo, double hi) {
  return lo + (hi - lo) * std::uniform_real_distribution<double>(0.0, 1.0)(rng);
}

SceneSpec sample_scene(const std::string& embodiment, const std::string& scenes, bool novel, std::mt19937_64& rng) {
  check(embodiment == "robot" || embodiment == "human", "sim: embodiment must be robot or human, got '",
        embodiment, "'");
  check(scenes == "lab" || scenes == "wild", "sim: scenes must be lab or wild, got '", scenes, "'");
  SceneSpec spec;
  spec.embodiment = embodiment;
  spec.name = scenes;
  if (scenes == "lab") return spec;
  // In-the-wild: table colour/texture, lighting, table height and distractors vary. The
  // novel ranges (ood) use hues and heights the training ranges do not cover.
  auto colour = [&](double lo, double hi) {
    return Eigen::Vector4d(uniform(rng, lo, hi), uniform(rng, lo, hi), uniform(rng, lo, hi), 1);
  };
  spec.table_height = novel ? (uniform(rng, 0, 1) < 0.5 ? uniform(rng, 0.69, 0.71) : uniform(rng, 0.79, 0.81))
                            : uniform(rng, 0.72, 0.78);
  if (novel) {
    spec.table_rgba = Eigen::Vector4d(uniform(rng, 0.1, 0.25), uniform(rng, 0.35, 0.6), uniform(rng, 0.1, 0.25), 1);
  } else {
    spec.table_rgba = colour(0.3, 0.9);
  }
  spec.table_rgba2 = uniform(rng, 0, 1) < 0.5 ? spec.table_rgba : Eigen::Vector4d(spec.table_rgba * 0.7);
  spec.table_rgba2[3] = 1;
  spec.floor_rgba = colour(0.1, 0.6);
  // Skin tones from light to dark.
  const double tone = uniform(rng, 0, 1);
  spec.skin_rgba = Eigen::Vector4d(0.95 - 0.55 * tone, 0.78 - 0.5 * tone, 0.66 - 0.45 * tone, 1);
  spec.light_dir = Eigen::Vector3d(uniform(rng, -0.6, 0.6), uniform(rng, -0.6, 0.6), -1);
  spec.light_diffuse = uniform(rng, 0.45, 0.9);
  spec.ambient = uniform(rng, 0.15, 0.4);
  // Distractors stand at the table's far corners, outside the task workspace.
  const int distractors = std::uniform_int_distribution<int>(1, 3)(rng);
  for (int i = 0; i < distractors; ++i) {
    ObjectSpec o;
    o.name = "distractor" + std::to_string(i);
    o.free = false;
    const int shape = std::uniform_int_distribution<int>(0, 2)(rng);
    o.shape = shape == 0 ? "box" : shape == 1 ? "cylinder" : "sphere";
    o.size = Eigen::Vector3d(uniform(rng, 0.02, 0.04), uniform(rng, 0.02, 0.04), uniform(rng, 0.02, 0.05));
    const double half_h = o.shape == "box" ? o.size[2] : o.shape == "cylinder" ? o.size[1] : o.size[0];
    const double side = (i % 2 == 0) ? 1.0 : -1.0;
    o.pos = Eigen::Vector3d(uniform(rng, 0.55, 0.7), side * uniform(rng, 0.25, 0.4), spec.table_height + half_h);
    o.yaw = uniform(rng, -3.14, 3.14);
    o.rgba = colour(0.05, 0.95);
    spec.objects.push_back(o);
  }
  return spec;
}

std::string build_mjcf(const SceneSpec& spec) {
  std::ostringstream x;
  x.precision(6);
  const double h = spec.table_height;
  x << "<mujoco model='egowam-" << spec.name << "'>\n"
    << "<compiler angle='radian'/>\n"
    << "<option timestep='" << spec.timestep << "' cone='elliptic' impratio='5'/>\n"
    // MuJoCo 2.2 sizes mjData from njmax (the dense constraint matrix: njmax^2 values, 72 MB at
    // 3000) and the stack from njmax^2 too (45.8 M values, 367 MB), and zeroes both twice per
    // scene (the compiler's test data and ours): 40 % of an evaluation episode went there.
    // Episodes of both tasks and embodiments peak at 88 constraints and 8 k stack values; a full
    // buffer ends the episode as unstable (World::unstable), never as silently other physics.
    // Neither size enters the physics.
    << "<size njmax='" << kSceneConstraints << "' nconmax='600' nstack='" << kSceneStack << "'/>\n"
    << "<visual>\n <global offwidth='" << spec.image_max << "' offheight='" << spec.image_max << "'/>\n"
    << " <quality shadowsize='0' offsamples='0'/>\n"
    << " <headlight ambient='" << spec.ambient << " " << spec.ambient << " " << spec.ambient
    << "' diffuse='0.25 0.25 0.25' specular='0 0 0'/>\n"
    << " <map znear='0.01' zfar='30'/>\n</visual>\n"
    << "<statistic extent='1.5' center='0.3 0 0.8'/>\n"
    << "<default>\n"
    << " <joint limited='true' damping='4' armature='0.05'/>\n"
    << " <geom condim='4' friction='1.2 0.02 0.001' solref='0.005 1' contype='1' conaffinity='3'/>\n"
    << " <default class='arm'><geom contype='0' conaffinity='0' rgba='0.35 0.36 0.4 1'/></default>\n"
    << " <default class='grip'><geom contype='2' conaffinity='1' friction='1.5 0.02 0.001'/></default>\n"
    << " <default class='skin'><geom contype='2' conaffinity='1' rgba='" << v4(spec.skin_rgba) << "' mass='0.012' friction='1.5 0.02 0.001'/></default>\n"
    << " <default class='finger'><joint range='0 1.7' damping='0.05' armature='0.002'/></default>\n"
    << "</default>\n"
    << "<asset>\n"
    << " <texture name='tex_table' type='2d' builtin='checker' width='64' height='64' rgb1='"
    << spec.table_rgba[0] << " " << spec.table_rgba[1] << " " << spec.table_rgba[2] << "' rgb2='"
    << spec.table_rgba2[0] << " " << spec.table_rgba2[1] << " " << spec.table_rgba2[2] << "'/>\n"
    << " <material name='mat_table' texture='tex_table' texrepeat='6 6'/>\n"
    << "</asset>\n"
    << "<worldbody>\n"
    << "<light directional='true' pos='0 0 3' dir='" << v3(spec.light_dir) << "' diffuse='" << spec.light_diffuse
    << " " << spec.light_diffuse << " " << spec.light_diffuse << "' specular='0.1 0.1 0.1' castshadow='false'/>\n"
    << "<geom name='floor' type='plane' size='3 3 0.1' rgba='" << v4(spec.floor_rgba) << "'/>\n"
    << "<geom name='table' type='box' pos='0.46 0 " << h - 0.02 << "' size='0.34 0.6 0.02' material='mat_table'/>\n"
    << "<geom name='table_legs' type='box' pos='0.46 0 " << (h - 0.04) / 2 << "' size='0.3 0.5 " << (h - 0.04) / 2
    << "' rgba='0.25 0.22 0.2 1' contype='0' conaffinity='0'/>\n";
  // The head carries the ego camera; the robot's head is a fixed mount, a human's moves.
  x << "<body name='head' mocap='true' pos='-0.05 0 1.25'>\n"
    << " <camera name='ego' fovy='70'/>\n</body>\n";
  if (spec.embodiment == "robot") {
    x << "<geom name='pedestal' type='box' pos='-0.03 0 " << (kArmBaseZ - 0.005) / 2 << "' size='0.08 0.42 "
      << (kArmBaseZ - 0.005) / 2 << "' rgba='0.3 0.3 0.3 1' contype='0' conaffinity='0'/>\n";
    write_arm(x, "left", kArmBaseY);
    write_arm(x, "right", -kArmBaseY);
  } else {
    write_hand(x, "left", Eigen::Vector3d(0.1, 0.3, h + 0.25));
    write_hand(x, "right", Eigen::Vector3d(0.1, -0.3, h + 0.25));
  }
  for (const ObjectSpec& o : spec.objects) {
    x << "<body name='" << o.name << "' pos='" << v3(o.pos) << "' euler='0 0 " << o.yaw << "'>\n";
    if (o.free) x << " <freejoint name='" << o.name << "_free'/>\n";
    x << " <geom name='" << o.name << "' type='" << o.shape << "' size='" << size_of(o) << "' rgba='" << v4(o.rgba)
      << "'";
    if (o.free) x << " mass='" << o.mass << "'";
    if (o.solref > 0) x << " solref='" << o.solref << " 1'";
    x << "/>\n</body>\n";
  }
  x << spec.task_mjcf;
  x << "</worldbody>\n";
  if (spec.embodiment == "robot") {
    x << "<actuator>\n";
    for (const char* side : {"left", "right"}) {
      const double kp[6] = {300, 400, 300, 150, 100, 80};
      for (int j = 0; j < 6; ++j)
        x << " <position name='" << side << "_a" << j + 1 << "' joint='" << side << "_j" << j + 1 << "' kp='" << kp[j]
          << "'/>\n";
      for (const char* tag : {"a", "b"})
        x << " <position name='" << side << "_jaw_" << tag << "' joint='" << side << "_jaw_" << tag
          << "' kp='250' forcelimited='true' forcerange='-12 12'/>\n";
    }
    x << "</actuator>\n";
  } else {
    x << "<equality>\n";
    for (const char* side : {"left", "right"})
      x << " <weld body1='hand_" << side << "_target' body2='hand_" << side << "' solref='0.01 1'/>\n";
    // Finger servos fast enough to follow a human's ~0.3 s closing command (the recorded closure
    // is the command, so its lag behind the fingers must be like the robot jaws').
    x << "</equality>\n<actuator>\n";
    for (const char* side : {"left", "right"})
      for (const char* f : {"f0", "f1", "f2", "thumb"})
        for (const char* seg : {"a", "b"})
          x << " <position name='hand_" << side << "_" << f << "_" << seg << "' joint='hand_" << side << "_" << f
            << "_" << seg << "' kp='2' forcelimited='true' forcerange='-1 1'/>\n";
    x << "</actuator>\n";
  }
  x << "</mujoco>\n";
  return x.str();
}

}  // namespace egowam::sim
