<!--
  Olaf, after Müller, Knoop et al., "Olaf: Bringing an Animated Character to Life in the Physical World".

  88.7 cm tall without hair, 14.9 kg, 25 actuated DoF: 6 per leg, 2 per shoulder, 3 in the neck, jaw,
  eyebrow and 4 in the eyes. Frames: x forward, y left, z up; metres, kilograms, radians.

  This file holds geometry, kinematics and masses. The actuator data (torque limits, PD gains,
  armature, damping, friction, thermal coefficients) live in params.yaml beside it and are applied by
  olaf.robot.load_robot() through mujoco.MjSpec, so there is one place to change each number. Loaded
  on its own (the MuJoCo viewer), the model is complete but uses placeholder actuator values.

  Legs. Identical, not mirrored: the right leg is the left leg rotated 180 degrees about its hip-yaw
  axis. The left leg therefore has its hip-roll actuator behind the hip and its knee bending forward;
  the right leg has the hip-roll actuator in front and its knee bending backward. Both legs use the
  same joint ranges and the same default angles. Only the snowball foot is bolted on turned by 180
  degrees on the right so that both feet face forward (its geoms sit at mirrored x).

  Collision bits. ground: contype 1, conaffinity 3. Foot spheres: 1 / 1, so they touch the ground and
  each other (the foot-foot penalty). Body shells (torso, head, upper legs, arms): 2 / 0, so they
  touch the ground only (terminations) and never each other. Everything else is visual.
-->
<mujoco model="olaf">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0016666666666666668" integrator="implicitfast" cone="pyramidal"
          iterations="10" ls_iterations="20"/>

  <visual>
    <global offwidth="1280" offheight="960"/>
    <headlight ambient="0.35 0.35 0.4" diffuse="0.6 0.6 0.6"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.55 0.6 0.68" rgb2="0.45 0.5 0.58"
             width="512" height="512" mark="edge" markrgb="0.7 0.75 0.8"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0.05"/>
    <material name="snow" rgba="0.95 0.97 1 1"/>
    <material name="snow_shade" rgba="0.86 0.9 0.96 1"/>
    <material name="coal" rgba="0.08 0.08 0.1 1"/>
    <material name="carrot" rgba="0.95 0.5 0.12 1"/>
    <material name="twig" rgba="0.42 0.27 0.14 1"/>
    <material name="metal" rgba="0.45 0.47 0.5 1"/>
    <material name="eye" rgba="0.98 0.98 0.98 1"/>
  </asset>

  <default>
    <joint damping="0.02" armature="0.005"/>
    <geom contype="0" conaffinity="0" group="1" density="0"/>
    <default class="shell">
      <geom contype="2" conaffinity="0" group="1" material="snow"/>
    </default>
    <!-- The foot snowballs are PU foam on a hard floor: a stiff, critically damped contact
         (solref 4 ms, 2.4 physics steps, MuJoCo's stable minimum being 2; damping ratio 1: the
         foam does not bounce). A 3 cm drop compresses it about 3 mm and the sole stops within
         10 ms (tests/test_robot.py); MuJoCo's default 20 ms spread a touchdown over ~12 steps. -->
    <default class="foot_sphere">
      <geom type="sphere" size="0.025" contype="1" conaffinity="1" group="3" friction="0.8 0.02 0.001"
            condim="3" solref="0.004 1" material="snow_shade"/>
    </default>
    <default class="mech">
      <geom group="2" material="metal"/>
    </default>
    <default class="leg">
      <joint armature="0.01" damping="0.02"/>
    </default>
    <default class="show">
      <joint armature="0.002" damping="0.01"/>
      <position kp="3" kv="0.15"/>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="1.5 -1.5 3" dir="-0.5 0.5 -1" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="floor" contype="1" conaffinity="3"
          friction="1 0.02 0.001" condim="3" group="0"/>

    <!-- Floating base: the upper snowball and the lower foam skirt that hides the hips.
         Origin at the hip centre. -->
    <body name="torso" pos="0 0 0.4">
      <freejoint name="root"/>
      <site name="imu" pos="0 0 0.08" size="0.01"/>
      <geom name="skirt" class="shell" type="ellipsoid" size="0.19 0.18 0.15" pos="0 0 -0.02" mass="0.8"/>
      <geom name="upper_body" class="shell" type="sphere" size="0.13" pos="0 0 0.17" mass="1.2"/>
      <!-- Batteries, three computers, hip-yaw actuators and frame: one block inside the body. -->
      <geom name="internals" class="mech" type="box" size="0.07 0.1 0.06" pos="0 0 0.09" mass="5.2"/>
      <geom name="button_1" type="sphere" size="0.013" pos="0.124 0 0.21" material="coal"/>
      <geom name="button_2" type="sphere" size="0.013" pos="0.13 0 0.16" material="coal"/>
      <geom name="button_3" type="sphere" size="0.014" pos="0.187 0 0.04" material="coal"/>

      <!-- Left leg. -->
      <body name="left_hip_yaw_link" pos="0 0.07 0">
        <joint name="left_hip_yaw" class="leg" axis="0 0 1" range="-0.7 0.7"/>
        <!-- the rear-facing hip-roll actuator -->
        <geom name="left_hip_roll_motor" class="mech" type="cylinder" size="0.04 0.025"
              pos="-0.035 0 -0.05" zaxis="1 0 0" mass="0.55"/>
        <body name="left_hip_roll_link" pos="0 0 -0.05">
          <joint name="left_hip_roll" class="leg" axis="1 0 0" range="-0.4 0.4"/>
          <geom name="left_hip_pitch_motor" class="mech" type="cylinder" size="0.04 0.02"
                pos="0 0.01 -0.03" zaxis="0 1 0" mass="0.55"/>
          <body name="left_thigh" pos="0 0.02 -0.03">
            <joint name="left_hip_pitch" class="leg" axis="0 1 0" range="-1.4 0.8"/>
            <geom name="left_thigh" class="shell" type="capsule" size="0.025" fromto="0 0 0 0 0 -0.14"
                  material="metal" mass="0.55"/>
            <body name="left_shin" pos="0 0 -0.14">
              <joint name="left_knee" class="leg" axis="0 1 0" range="0 2.0"/>
              <geom name="left_shin" class="mech" type="capsule" size="0.02" fromto="0 0 0 0 0 -0.14"
                    mass="0.3"/>
              <body name="left_ankle_link" pos="0 0 -0.14">
                <joint name="left_ankle_pitch" class="leg" axis="0 1 0" range="-1.2 0.8"/>
                <geom name="left_ankle_link" class="mech" type="sphere" size="0.018" mass="0.1"/>
                <body name="left_foot">
                  <joint name="left_ankle_roll" class="leg" axis="1 0 0" range="-0.4 0.4"/>
                  <geom name="left_foot_ball" type="ellipsoid" size="0.07 0.052 0.038" pos="0 0 -0.03"
                        material="snow" mass="0.25"/>
                  <geom name="left_heel_in" class="foot_sphere" pos="-0.045 -0.025 -0.037"/>
                  <geom name="left_heel_out" class="foot_sphere" pos="-0.045 0.025 -0.037"/>
                  <geom name="left_toe_in" class="foot_sphere" pos="0.045 -0.025 -0.037"/>
                  <geom name="left_toe_out" class="foot_sphere" pos="0.045 0.025 -0.037"/>
                  <site name="left_foot" pos="0 0 -0.062" size="0.01"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <!-- Right leg: the left leg's bodies turned by 180 degrees about z (quat 0 0 0 1). -->
      <body name="right_hip_yaw_link" pos="0 -0.07 0" quat="0 0 0 1">
        <joint name="right_hip_yaw" class="leg" axis="0 0 1" range="-0.7 0.7"/>
        <geom name="right_hip_roll_motor" class="mech" type="cylinder" size="0.04 0.025"
              pos="-0.035 0 -0.05" zaxis="1 0 0" mass="0.55"/>
        <body name="right_hip_roll_link" pos="0 0 -0.05">
          <joint name="right_hip_roll" class="leg" axis="1 0 0" range="-0.4 0.4"/>
          <geom name="right_hip_pitch_motor" class="mech" type="cylinder" size="0.04 0.02"
                pos="0 0.01 -0.03" zaxis="0 1 0" mass="0.55"/>
          <body name="right_thigh" pos="0 0.02 -0.03">
            <joint name="right_hip_pitch" class="leg" axis="0 1 0" range="-1.4 0.8"/>
            <geom name="right_thigh" class="shell" type="capsule" size="0.025" fromto="0 0 0 0 0 -0.14"
                  material="metal" mass="0.55"/>
            <body name="right_shin" pos="0 0 -0.14">
              <joint name="right_knee" class="leg" axis="0 1 0" range="0 2.0"/>
              <geom name="right_shin" class="mech" type="capsule" size="0.02" fromto="0 0 0 0 0 -0.14"
                    mass="0.3"/>
              <body name="right_ankle_link" pos="0 0 -0.14">
                <joint name="right_ankle_pitch" class="leg" axis="0 1 0" range="-1.2 0.8"/>
                <geom name="right_ankle_link" class="mech" type="sphere" size="0.018" mass="0.1"/>
                <body name="right_foot">
                  <joint name="right_ankle_roll" class="leg" axis="1 0 0" range="-0.4 0.4"/>
                  <!-- The foot faces forward: geoms at mirrored x and y in this turned frame. -->
                  <geom name="right_foot_ball" type="ellipsoid" size="0.07 0.052 0.038" pos="0 0 -0.03"
                        material="snow" mass="0.25"/>
                  <geom name="right_heel_in" class="foot_sphere" pos="0.045 -0.025 -0.037"/>
                  <geom name="right_heel_out" class="foot_sphere" pos="0.045 0.025 -0.037"/>
                  <geom name="right_toe_in" class="foot_sphere" pos="-0.045 -0.025 -0.037"/>
                  <geom name="right_toe_out" class="foot_sphere" pos="-0.045 0.025 -0.037"/>
                  <site name="right_foot" pos="0 0 -0.062" quat="0 0 0 1" size="0.01"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <!-- Neck: pitch nearest the body (it carries the head's gravity moment), then yaw, then roll,
           all inside the slim costumed neck under the heavy head. -->
      <body name="neck_pitch_link" pos="0 0 0.18">
        <joint name="neck_pitch" axis="0 1 0" range="-0.9 0.5" armature="0.0045" damping="0.016"/>
        <geom name="neck_pitch_link" class="mech" type="cylinder" size="0.03 0.025" zaxis="0 1 0"
              mass="0.2"/>
        <body name="neck_yaw_link" pos="0 0 0.062">
          <joint name="neck_yaw" axis="0 0 1" range="-1.2 1.2" armature="0.0045" damping="0.016"/>
          <geom name="neck_yaw_link" class="mech" type="cylinder" size="0.03 0.02" mass="0.2"/>
          <body name="head" pos="0 0 0.062">
            <joint name="neck_roll" axis="1 0 0" range="-0.4 0.4" armature="0.0045" damping="0.016"/>
            <geom name="head" class="shell" type="ellipsoid" size="0.14 0.115 0.1" pos="0 0 0.083"
                  mass="2.05"/>
            <geom name="nose" type="capsule" size="0.012" fromto="0.14 0 0.07 0.22 0 0.075"
                  material="carrot"/>
            <site name="head" pos="0 0 0.083" size="0.01"/>

            <body name="jaw" pos="0.02 0 0.03">
              <joint name="jaw" class="show" axis="0 1 0" range="0 0.6"/>
              <geom name="jaw" type="ellipsoid" size="0.12 0.1 0.03" pos="0.01 0 -0.01" material="snow"
                    mass="0.08"/>
            </body>
            <body name="eyebrow" pos="0.1 0 0.16">
              <joint name="eyebrow" class="show" axis="0 1 0" range="-0.3 0.3"/>
              <geom name="eyebrow" type="capsule" size="0.006" fromto="0 -0.06 0 0 0.06 0" material="coal"
                    mass="0.01"/>
            </body>
            <body name="eye_carrier" pos="0.09 0 0.12">
              <joint name="eye_pitch" class="show" axis="0 1 0" range="-0.4 0.4"/>
              <geom name="eye_carrier" class="mech" type="box" size="0.01 0.04 0.008" mass="0.02"/>
              <body name="left_eye" pos="0.02 0.035 0">
                <joint name="left_eye_yaw" class="show" axis="0 0 1" range="-0.6 0.6"/>
                <geom name="left_eye" type="sphere" size="0.025" material="eye" mass="0.015"/>
                <geom name="left_pupil" type="sphere" size="0.01" pos="0.02 0 0" material="coal"/>
              </body>
              <body name="right_eye" pos="0.02 -0.035 0">
                <joint name="right_eye_yaw" class="show" axis="0 0 1" range="-0.6 0.6"/>
                <geom name="right_eye" type="sphere" size="0.025" material="eye" mass="0.015"/>
                <geom name="right_pupil" type="sphere" size="0.01" pos="0.02 0 0" material="coal"/>
              </body>
            </body>
            <body name="eyelid" pos="0.1 0 0.125">
              <joint name="eyelid" class="show" axis="0 1 0" range="0 1.2"/>
              <geom name="eyelid" type="capsule" size="0.004" fromto="0 -0.06 0.02 0 0.06 0.02" material="snow"
                    mass="0.01"/>
            </body>
          </body>
        </body>
      </body>

      <!-- Arms: twigs on magnets, driven through spherical 5-bars from actuators in the torso.
           Modelled in functional coordinates: swing (about y), then pitch (about the forward axis,
           positive raises the arm). -->
      <body name="left_shoulder" pos="0 0.125 0.18">
        <joint name="left_shoulder_swing" class="show" axis="0 1 0" range="-1.2 1.2"/>
        <geom name="left_shoulder" class="mech" type="sphere" size="0.015" mass="0.05"/>
        <body name="left_arm">
          <joint name="left_shoulder_pitch" class="show" axis="1 0 0" range="-0.5 1.2"/>
          <geom name="left_arm" class="shell" type="capsule" size="0.01"
                fromto="0 0 0 0 0.22 -0.08" material="twig" mass="0.2"/>
        </body>
      </body>
      <body name="right_shoulder" pos="0 -0.125 0.18">
        <joint name="right_shoulder_swing" class="show" axis="0 1 0" range="-1.2 1.2"/>
        <geom name="right_shoulder" class="mech" type="sphere" size="0.015" mass="0.05"/>
        <body name="right_arm">
          <joint name="right_shoulder_pitch" class="show" axis="-1 0 0" range="-0.5 1.2"/>
          <geom name="right_arm" class="shell" type="capsule" size="0.01"
                fromto="0 0 0 0 -0.22 -0.08" material="twig" mass="0.2"/>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- Backbone (legs + neck): torque motors; the PD loop, its first-order hold and low-pass run in
       olaf.actuators so the thermal model sees the torque that is applied. Ranges are set from
       params.yaml. Show functions: position servos, as the robot's Dynamixels. -->
  <actuator>
    <motor name="left_hip_yaw" joint="left_hip_yaw" ctrlrange="-23.7 23.7"/>
    <motor name="left_hip_roll" joint="left_hip_roll" ctrlrange="-34 34"/>
    <motor name="left_hip_pitch" joint="left_hip_pitch" ctrlrange="-34 34"/>
    <motor name="left_knee" joint="left_knee" ctrlrange="-34 34"/>
    <motor name="left_ankle_pitch" joint="left_ankle_pitch" ctrlrange="-23.7 23.7"/>
    <motor name="left_ankle_roll" joint="left_ankle_roll" ctrlrange="-23.7 23.7"/>
    <motor name="right_hip_yaw" joint="right_hip_yaw" ctrlrange="-23.7 23.7"/>
    <motor name="right_hip_roll" joint="right_hip_roll" ctrlrange="-34 34"/>
    <motor name="right_hip_pitch" joint="right_hip_pitch" ctrlrange="-34 34"/>
    <motor name="right_knee" joint="right_knee" ctrlrange="-34 34"/>
    <motor name="right_ankle_pitch" joint="right_ankle_pitch" ctrlrange="-23.7 23.7"/>
    <motor name="right_ankle_roll" joint="right_ankle_roll" ctrlrange="-23.7 23.7"/>
    <motor name="neck_pitch" joint="neck_pitch" ctrlrange="-23.7 23.7"/>
    <motor name="neck_yaw" joint="neck_yaw" ctrlrange="-23.7 23.7"/>
    <motor name="neck_roll" joint="neck_roll" ctrlrange="-23.7 23.7"/>
    <position name="left_shoulder_swing" joint="left_shoulder_swing" class="show" forcerange="-6 6"/>
    <position name="left_shoulder_pitch" joint="left_shoulder_pitch" class="show" forcerange="-6 6"/>
    <position name="right_shoulder_swing" joint="right_shoulder_swing" class="show" forcerange="-6 6"/>
    <position name="right_shoulder_pitch" joint="right_shoulder_pitch" class="show" forcerange="-6 6"/>
    <position name="jaw" joint="jaw" class="show" forcerange="-6 6"/>
    <position name="eyebrow" joint="eyebrow" class="show" forcerange="-2 2"/>
    <position name="left_eye_yaw" joint="left_eye_yaw" class="show" forcerange="-2 2"/>
    <position name="right_eye_yaw" joint="right_eye_yaw" class="show" forcerange="-2 2"/>
    <position name="eye_pitch" joint="eye_pitch" class="show" forcerange="-2 2"/>
    <position name="eyelid" joint="eyelid" class="show" forcerange="-2 2"/>
  </actuator>
  <!-- qpos order: root (7), left leg (6), right leg (6), neck pitch/yaw/roll, jaw, eyebrow,
       eye_pitch, left/right eye yaw, eyelid, left/right shoulder swing and pitch.
       stand: knees bent 0.8 rad, feet flat and just touching the ground.
       look_up: stand with the head pitched up by 0.7 rad, the paper's thermal experiment. -->
  <keyframe>
    <key name="stand" qpos="0 0 0.399897 1 0 0 0  0 0 -0.4 0.8 -0.4 0  0 0 -0.4 0.8 -0.4 0  0 0 0  0 0 0 0 0 0  0 0 0 0"/>
    <key name="look_up" qpos="0 0 0.399897 1 0 0 0  0 0 -0.4 0.8 -0.4 0  0 0 -0.4 0.8 -0.4 0  -0.7 0 0  0 0 0 0 0 0  0 0 0 0"/>
  </keyframe>
</mujoco>
