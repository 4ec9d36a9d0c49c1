# Reward set of the standing policy: Table II terms with Table III's "Standing" weights.
# reward = dt * sum_i weight_i * term_i (dt = 0.02 s); penalties are negative terms with positive
# weights, as in the paper. A weight of 0 removes a term (e.g. rewards.neck_temperature.weight=0).
# Term parameters (kernel scales, CBF constants) default to Table II's and the paper's values.
# Every term's expression and both tasks' weights side by side: docs/environment.md, "Rewards".

# Imitation
torso_position_xy: {weight: 1.0}
torso_orientation: {weight: 2.0}
linear_velocity_xy: {weight: 1.5}
linear_velocity_z: {weight: 1.0}
angular_velocity_xy: {weight: 0.5}    # not in Table III: BDX's value (Table II lists the term)
angular_velocity_z: {weight: 1.5}
leg_joint_position: {weight: 15.0, func: joint_position, params: {joints: legs}}
neck_joint_position: {weight: 40.0, func: joint_position, params: {joints: neck}}
leg_joint_velocity: {weight: 1.0e-3, func: joint_velocity, params: {joints: legs}}
neck_joint_velocity: {weight: 0.5, func: joint_velocity, params: {joints: neck}}
contact: {weight: 2.0}
survival: {weight: 20.0}
# Regularisation
joint_torques: {weight: 1.0e-3}
joint_acceleration: {weight: 2.5e-6}
leg_action_rate: {weight: 2.0, func: action_rate, params: {joints: legs}}
neck_action_rate: {weight: 5.0, func: action_rate, params: {joints: neck}}
leg_action_acceleration: {weight: 0.5, func: action_acceleration, params: {joints: legs}}
neck_action_acceleration: {weight: 15.0, func: action_acceleration, params: {joints: neck}}
# Limits
# the paper's weight; a doubled one did not lower the neck's level (docs/studies/2026-12-21-thermal-level.md)
# T_max: thermal.T_max (envs/common.yaml)
neck_temperature: {weight: 2.0, func: temperature_barrier, params: {joints: neck, gamma: 0.312}}
joint_limits: {weight: 0.5, params: {margin: 0.1, gamma: 20.0}}
foot_foot_collision: {weight: 10.0}
# Impact reduction
impact_reduction: {weight: 2.5e-3, params: {a_max: 100.0}}   # m/s^2 (terms/rewards.py: why a rate)
