# Reward set of the walking policy: Table II terms with Table III's "Walking" weights.
# reward = dt * sum_i weight_i * term_i (dt = 0.02 s); see stand.yaml.

# Imitation
torso_position_xy: {weight: 4.0}
torso_orientation: {weight: 1.5}
linear_velocity_xy: {weight: 2.5}
linear_velocity_z: {weight: 1.0}
angular_velocity_xy: {weight: 0.5}    # not in Table III: BDX's value (Table II lists the term)
angular_velocity_z: {weight: 1.5}
leg_joint_position: {weight: 15.0, func: joint_position, params: {joints: legs}}
neck_joint_position: {weight: 40.0, func: joint_position, params: {joints: neck}}
leg_joint_velocity: {weight: 1.0e-3, func: joint_velocity, params: {joints: legs}}
neck_joint_velocity: {weight: 0.5, func: joint_velocity, params: {joints: neck}}
contact: {weight: 1.0}
survival: {weight: 20.0}
# Regularisation
joint_torques: {weight: 1.0e-3}
joint_acceleration: {weight: 2.5e-6}
leg_action_rate: {weight: 5.0, func: action_rate, params: {joints: legs}}
neck_action_rate: {weight: 10.0, func: action_rate, params: {joints: neck}}
leg_action_acceleration: {weight: 1.0, func: action_acceleration, params: {joints: legs}}
neck_action_acceleration: {weight: 10.0, func: action_acceleration, params: {joints: neck}}
# Limits
# T_max: thermal.T_max (envs/common.yaml)
neck_temperature: {weight: 2.0, func: temperature_barrier, params: {joints: neck, gamma: 0.312}}
joint_limits: {weight: 0.2, params: {margin: 0.1, gamma: 20.0}}
foot_foot_collision: {weight: 10.0}
# Impact reduction
# Table III's weight; four times it lowers the swing below the reference's (docs/studies/2026-12-21-impact-weight.md)
impact_reduction: {weight: 2.5e-3, params: {a_max: 100.0}}   # m/s^2 (terms/rewards.py: why a rate)
