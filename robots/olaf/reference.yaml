# Animation-reference generator parameters for Olaf (olaf.reference; see docs/reference.md).
# Every number here shapes the cached library: changing one rebuilds the cache automatically
# (robots/olaf/cache/reference_<hash>.npz, keyed by this content + olaf.xml + params.yaml).
# Units: s, m, rad, m/s, rad/s.

path_frame:                 # online only (not part of the cache key)
  time_constant: 1.0        # standing: first-order convergence toward the feet (BDX replica)
  max_distance: 0.25        # clamp of the frame's position to the torso (BDX replica)
  max_yaw: 0.6              # clamp of the frame's heading to the torso (BDX replica)

walk:
  # Olaf: small snowball feet under a big round body, short legs hidden in the skirt. A quick,
  # short-stepping, cheerful waddle: 0.36 s steps (2.8 steps/s), a visible side-to-side sway of
  # the body (about +-2.5 cm from the LIPM) with the torso rolling 4 degrees over the stance foot.
  period: 0.72              # gait cycle (two steps); 0.8 s strides over-extend the turned right leg
                            # at the (0.4, -0.15, 0.8) corner (its hip pitch meets its 0.8 rad limit)
  double_support: 0.25      # of each step: holds the heel-to-flat and flat-to-toe rolls; longer
                            # double support shortens the swing (0.27 s here) and speeds the knee
  stance_width: null        # null: the stand keyframe's 0.18 m between the foot sites
  step_height: 0.05         # swing bump of the sole site; the lowest sphere clears >= 3 cm
  swing_outward: 0.01       # swing path bulges 1 cm away from the other foot
  com_height: 0.455         # mean CoM height (stand keyframe: 0.464): knees stay bent
  bob: 0.005                # CoM bob, highest at mid single support
  waddle_roll: 0.07         # torso roll toward the stance foot (4 deg)
  lean_per_speed: 0.12      # torso pitch per m/s forward (2.7 deg at 0.4 m/s)
  heel_toe: true            # false: the flat-foot ablation (paper, "Tracking Performance")
  heel_strike_angle: 0.15   # toe up at heel strike (9 deg) at and above heel_toe_full_speed ...
  toe_off_angle: 0.15       # ... heel up at lift-off (9 deg); the foot keeps rolling through the
                            # swing: heel up ~23 deg after lift-off, toe up ~24 deg before strike
  heel_toe_full_speed: 0.25 # |vx| where the roll angles reach full size; stepping in place is flat
  front_roll: 0.45          # the landing foot rolls flat in the first 45% of double support ...
  rear_roll: 0.45           # ... and the rear foot rolls onto its toe in the last 45%, while the
  zmp_sharpness: 2.0        # ZMP crosses between them (transfer u^k / (u^k + (1-u)^k), k = 2)
  zmp_travel: 0.02          # heel-to-toe ZMP travel along the stance foot in single support
  dynamics_passes: 2        # re-plan the CoM twice for the ZMP offset of the full multibody motion
                            # (swing legs, torso roll; measured with mj_inverse): 4-8 cm -> < 5 mm
  # Command grid. Speed range scaled from BDX (0.7 / 0.4 / 1.8) for a robot whose legs are hidden
  # in the skirt: the whole box is reachable by the IK with >= 0.1 rad joint-limit margin.
  vx: [-0.2, -0.1, 0.0, 0.2, 0.4]
  vy: [-0.15, -0.075, 0.0, 0.075, 0.15]
  yaw_rate: [-0.8, -0.4, 0.0, 0.4, 0.8]
  n_phase: 50

stand:
  # Torso orientation relative to the path frame (q = qz(yaw) qy(pitch) qx(roll)) and torso
  # height; feet fixed at the stance, CoM over their midpoint. Every corner of this box is
  # reachable (height 0.41 with roll and yaw is not: the legs are nearly straight there).
  roll: [-0.12, -0.06, 0.0, 0.06, 0.12]
  pitch: [-0.2, -0.1, 0.0, 0.12, 0.25]
  yaw: [-0.35, -0.175, 0.0, 0.175, 0.35]
  height: [0.33, 0.35, 0.37, 0.385, 0.40]   # stand keyframe: 0.40

ik:
  max_iters: 60
  tol: 1.0e-7               # Newton stops below this residual (m, rad)
  damping: 1.0e-4
  pos_tol: 0.002            # generation fails above 2 mm ...
  rot_tol: 0.0174533        # ... or 1 deg of foot pose error

workers: 2                  # processes for offline generation
