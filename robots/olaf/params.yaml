# Actuator and thermal parameters of Olaf's 25 actuators, applied to olaf.xml by olaf.robot.load_robot().
#
# The paper names the actuator families ("Unitree and Dynamixel actuators") and gives the neck's
# thermal fit (Table I) but not the rest. Values below say where they come from:
#   [BDX]   Grandia et al., RSS 2024, the predecessor robot from the same lab (see shared NOTES.md):
#           A1-class (34 N m, 20 rad/s) on hip roll, hip pitch and knee; Go1-class (23.7 N m, 28.8 rad/s)
#           on hip yaw, ankles and lower neck; their actuator-model tables (kP, kD, torque-speed knee,
#           friction, reflected inertia).
#   [GO-M8010] Unitree GO-M8010-6 data: 23.7 N m, rotor 1.118e-4 kg m^2 x 6.33^2 = 4.5e-3 reflected.
#   [XH540] Dynamixel XH540-V150: 6.4 N m stall at 24 V.
#   [Olaf]  the paper: neck thermal model (alpha, beta, T_ambient) = (0.038, 0.377, 43.94).
#   [ours]  an assumption of this project, with the reason beside it.
#
# Units: N m, rad, rad/s, kg m^2, N m s/rad; thermal alpha in 1/s, beta in degC/(s (N m)^2), degC.
# Thermal model (paper eq. temp_model): dT/dt = -alpha (T - T_ambient) + beta tau^2.

actuator_classes:
  # Hip roll, hip pitch, knee.
  a1:
    tau_max: 34.0          # [BDX]
    vel_derate: 7.4        # [BDX] speed where the torque limit starts to fall
    vel_max: 20.0          # [BDX] the limit reaches zero here
    kp: 60.0               # [ours] BDX's 15 sags the bent knees of a 14.9 kg robot by ~0.2 rad and, in
    kd: 2.0                #        series with the ankles, cannot hold the stand pose (see go1_ankle);
                           #        60 gives ~8 Hz on the reflected inertia, damping ratio ~0.8
    armature: 0.011        # [BDX] reflected inertia
    damping: 0.023         # [BDX] viscous friction
    frictionloss: 0.45     # [BDX] static friction
    thermal: {alpha: 0.01, beta: 0.005, T_ambient: 35.0}   # [ours] big motor: 10 N m held -> +50 degC, tau 100 s
  # Hip yaw.
  go1:
    tau_max: 23.7          # [BDX] [GO-M8010]
    vel_derate: 10.6       # [BDX]
    vel_max: 28.8          # [BDX]
    kp: 20.0               # [ours] ~8 Hz on ~0.007 kg m^2, damping ratio ~1
    kd: 0.8
    armature: 0.0045       # [GO-M8010]
    damping: 0.016         # [BDX]
    frictionloss: 0.15     # [BDX]
    thermal: {alpha: 0.015, beta: 0.012, T_ambient: 35.0}  # [ours] 8 N m held -> +51 degC, tau 67 s
  # Ankle pitch, ankle roll: Go1-class, stiffer. Standing on flat feet is an inverted pendulum on the
  # ankles: with the CoM 0.46 m up, gravity tips it by m g h = 67 N m/rad, so the two ankles together
  # must be clearly stiffer than that, the knees and hips being in series, for the PD alone to hold
  # the stand pose (BDX's 10 is not).
  go1_ankle:
    tau_max: 23.7          # [BDX] [GO-M8010]
    vel_derate: 10.6       # [BDX]
    vel_max: 28.8          # [BDX]
    kp: 80.0               # [ours] 2 x 80 > 67 N m/rad with margin for the hips and knees in series;
    kd: 1.5                #        ~20 Hz on the light foot, damping ratio ~1 on ~0.005 kg m^2
    armature: 0.0045       # [GO-M8010]
    damping: 0.016         # [BDX]
    frictionloss: 0.15     # [BDX]
    thermal: {alpha: 0.015, beta: 0.012, T_ambient: 35.0}  # [ours] as go1
  # Neck pitch, yaw, roll: Go1-class motors in the slim costumed neck, with the paper's thermal fit.
  neck:
    tau_max: 23.7          # [BDX] lower neck Go1-class
    vel_derate: 10.6
    vel_max: 28.8
    kp: 30.0               # [ours] head inertia ~0.09 kg m^2 about neck pitch: ~2.9 Hz; the look_up
    kd: 1.5                #        gravity load (2.5 N m) sags 0.08 rad, which the policy offsets
    armature: 0.0045       # [GO-M8010]
    damping: 0.016         # [BDX]
    frictionloss: 0.15     # [BDX]
    thermal: {alpha: 0.038, beta: 0.377, T_ambient: 43.94} # [Olaf] Table I
  # Arms (through spherical 5-bars), jaw: Dynamixel XH540-class position servos.
  dynamixel_large:
    tau_max: 6.4           # [XH540]
    kp: 3.0                # [ours] stiff enough to track animation at the light arms and jaw
    kd: 0.15
    armature: 0.002        # [ours] small: these servos see little load
    damping: 0.01
    frictionloss: 0.0
    thermal: {alpha: 0.02, beta: 0.05, T_ambient: 40.0}    # [ours] not used by any reward
  # Eyebrow, eyes, eyelid: small Dynamixel-class servos behind the face.
  dynamixel_small:
    tau_max: 2.0           # [ours] XL/XC-class
    kp: 3.0
    kd: 0.15
    armature: 0.002
    damping: 0.01
    frictionloss: 0.0
    thermal: {alpha: 0.02, beta: 0.05, T_ambient: 40.0}    # [ours] not used by any reward

# Which class drives each joint. Backbone joints (legs + neck) are torque motors driven by
# olaf.actuators; the rest are position servos inside MuJoCo.
joints:
  left_hip_yaw: go1
  left_hip_roll: a1
  left_hip_pitch: a1
  left_knee: a1
  left_ankle_pitch: go1_ankle
  left_ankle_roll: go1_ankle
  right_hip_yaw: go1
  right_hip_roll: a1
  right_hip_pitch: a1
  right_knee: a1
  right_ankle_pitch: go1_ankle
  right_ankle_roll: go1_ankle
  neck_pitch: neck
  neck_yaw: neck
  neck_roll: neck
  left_shoulder_swing: dynamixel_large
  left_shoulder_pitch: dynamixel_large
  right_shoulder_swing: dynamixel_large
  right_shoulder_pitch: dynamixel_large
  jaw: dynamixel_large
  eyebrow: dynamixel_small
  left_eye_yaw: dynamixel_small
  right_eye_yaw: dynamixel_small
  eye_pitch: dynamixel_small
  eyelid: dynamixel_small
