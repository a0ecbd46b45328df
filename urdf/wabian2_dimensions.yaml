# WABIAN-2-class humanoid: every dimension of urdf/wabian2.urdf, with where it comes from.
# Units: lengths [m], masses [kg], angles [rad], angular velocity [rad/s], torque [N·m].
#
# Sources
#  [W2]  Ogura et al., "Development of a new humanoid robot WABIAN-2", ICRA 2006, and the
#        WABIAN-2R fact sheet of Waseda's Takanishi lab: height about 1.5 m, mass about 64 kg,
#        2-DoF waist (roll, yaw) above the pelvis, 6-DoF legs with yaw-roll-pitch hips and
#        pitch-roll ankles (the paper implemented here uses WABIAN-2 with a Multisense SL head).
#  [WIN] D. A. Winter, "Biomechanics and Motor Control of Human Movement", 4th ed., Table 4.1:
#        segment lengths as fractions of body height H and segment masses as fractions of body
#        mass, used where [W2] publishes no figure, scaled to H = 1.5 m.
#  [MSL] Carnegie Robotics Multisense SL data sheet: stereo baseline 0.07 m, 1024x544 mode.
#  [D]   A design choice of this model, explained next to the value.
#
# Frames follow REP 103 (x forward, y left, z up) and REP 120 (base_link = pelvis, l_sole/r_sole on
# the contact surface). The robot is described in its zero configuration: legs straight, arms
# hanging, head level. Right-side values are the left ones mirrored in y.

base:                       # base_link = the pelvis ("waist link" of the paper)
  mass: 9.0                 # [D] pelvis structure + hip-yaw actuators; [WIN] pelvis 0.142 of mass (9.1 kg)
  box: [0.20, 0.26, 0.14]   # [D] collision/visual box, centred at base_box_center
  box_center: [0.0, 0.0, -0.02]

leg:
  hip_offset: [0.0, 0.08, -0.07]  # left hip centre (where the 3 hip axes meet) in base_link.
                                  # [WIN] hip width 0.191 H = 0.29 m outer; joint centres 0.16 m apart [D]
  thigh_length: 0.33        # hip centre -> knee axis. [WIN] 0.245 H = 0.37 m; shortened to the
                            # 0.30-0.33 m of human-sized bipeds (WABIAN-2, HRP-2) [D]
  shank_length: 0.33        # knee axis -> ankle centre (where the 2 ankle axes meet) [D], as thigh
  ankle_height: 0.08        # ankle centre above the sole plane. [WIN] 0.039 H = 0.06 m; robot
                            # ankles carry actuators and a force sensor [D]
  sole: [0.24, 0.13, 0.03]  # foot plate: length, width, thickness. [WIN] foot 0.152 H x 0.055 H
                            # = 0.23 x 0.08 m; robot soles are wider for support area [D]
  sole_center: [0.0, 0.0]   # sole centre (x, y) relative to the point under the ankle [D]
  thigh_radius: 0.06        # collision cylinders [D]
  shank_radius: 0.05
  masses:                   # [D] sums to 13.3 kg a leg; [WIN] thigh+shank+foot = 0.161 of mass
    hip_yaw_link: 0.8       #     (10.3 kg) — robot legs are heavier (actuators)
    hip_roll_link: 1.5
    thigh: 5.5
    shank: 3.5
    ankle_pitch_link: 0.5
    foot: 1.5
  limits:                   # [lower, upper] [rad], max velocity [rad/s], max effort [N·m] [D]
    hip_yaw:     [-0.70, 0.70, 5.0, 100.0]
    hip_roll:    [-0.50, 0.60, 5.0, 200.0]   # left leg: positive = outward (abduction)
    hip_pitch:   [-1.80, 0.70, 6.0, 250.0]   # negative = thigh forward (flexion)
    knee_pitch:  [0.00, 2.60, 6.0, 250.0]    # positive = knee bends (shank backward)
    ankle_pitch: [-1.00, 1.00, 6.0, 200.0]
    ankle_roll:  [-0.60, 0.60, 5.0, 150.0]

trunk:
  waist_offset: [0.0, 0.0, 0.10]  # trunk yaw/roll axes origin in base_link [D]
  masses: {trunk_yaw_link: 1.0, torso: 17.0}  # [WIN] abdomen+thorax 0.355 of mass (22.7 kg)
                                              # minus arms' shoulder actuators [D]
  torso_box: [0.24, 0.30, 0.36]   # chest box [D]; [WIN] chest breadth ~0.2 H
  torso_box_center: [0.0, 0.0, 0.20]
  limits:
    trunk_yaw:  [-0.80, 0.80, 3.0, 150.0]
    trunk_roll: [-0.40, 0.40, 3.0, 150.0]

arm:
  shoulder_offset: [0.0, 0.23, 0.30]  # left shoulder centre in torso frame. [WIN] shoulder
                                      # height 0.818 H; biacromial breadth 0.259 H (0.39 m) [D]
  upper_arm_length: 0.26    # [WIN] 0.186 H = 0.28 m
  forearm_length: 0.25      # elbow -> wrist+hand centre. [WIN] forearm 0.146 H = 0.22 m + hand
  upper_arm_radius: 0.045
  forearm_radius: 0.04
  masses: {shoulder_pitch_link: 0.5, shoulder_roll_link: 0.5, upper_arm: 1.8, forearm: 1.2}
                            # [WIN] arm 0.05 of mass (3.2 kg); robot arm 4.0 kg with actuators [D]
  limits:
    shoulder_pitch: [-3.00, 1.50, 5.0, 80.0]
    shoulder_roll:  [-0.30, 2.50, 5.0, 80.0]  # left arm: positive = outward
    shoulder_yaw:   [-1.50, 1.50, 5.0, 40.0]
    elbow_pitch:    [-2.50, 0.00, 5.0, 40.0]  # negative = forearm forward (flexion)

head:
  neck_offset: [0.0, 0.0, 0.40]   # neck yaw/pitch origin in torso frame [D]
  masses: {neck_yaw_link: 0.3, head: 2.0}   # [WIN] head+neck 0.081 of mass (5.2 kg); the
                                            # Multisense S7/SL stereo head is lighter [D]
  head_box: [0.16, 0.16, 0.18]    # head + sensor housing [D]
  head_box_center: [0.02, 0.0, 0.10]
  limits:
    neck_yaw:   [-1.20, 1.20, 3.0, 20.0]
    neck_pitch: [-0.50, 1.50, 3.0, 20.0]  # positive = look down (far enough to see the feet)
  camera_center: [0.10, 0.0, 0.12] # multisense/head frame in head: front face of the head [D]
  stereo_baseline: 0.07            # [MSL] left/right optical frames are +-baseline/2 in y

frame_mass: 0.0  # fixed frames (soles, cameras) carry no mass
