# Robot posture and simulation defaults. Units: [m], [rad], [s].
standing:
  pelvis_height: 0.76     # [m] base_link above the floor when standing (straight legs: 0.81 m)
  feet_y: 0.10            # [m] lateral distance of each sole frame from the pelvis centre line
  joints:                 # [rad] joints other than the legs; unnamed joints are 0
    l_shoulder_roll: 0.12
    r_shoulder_roll: -0.12
    l_elbow_pitch: -0.30
    r_elbow_pitch: -0.30
    neck_pitch: 1.00      # [rad] head pitched down: the camera sees the floor from 0.2 m to 2 m ahead

simulation:
  time_step: 0.001        # [s] physics step (1 kHz)
  solver_iterations: 50   # PyBullet constraint solver iterations per step
  position_gain: 0.3      # PyBullet POSITION_CONTROL positionGain
  velocity_gain: 1.0      # PyBullet POSITION_CONTROL velocityGain
  floor_friction: 0.8     # lateral friction of the plain floor of `stand` (dimensionless)
