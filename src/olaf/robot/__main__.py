"""``python -m olaf.robot``: the model's vital numbers against the paper's, and whether PD alone
holds the ``stand`` keyframe (exit 1 if not)."""

from __future__ import annotations

import mujoco

from olaf.robot import GROUPS, hold_stand_under_pd, load_robot, standing_height


def main() -> None:
    """`python -m olaf.robot`: print the model's vital numbers and check that it stands."""
    robot = load_robot()
    m = robot.model
    print(f"Olaf model: {robot.xml_path}")
    print(
        f"  actuated DoF      {m.nu} "
        f"(backbone {len(GROUPS['backbone'])}, show {len(GROUPS['show'])})"
    )
    print(f"  total mass        {robot.total_mass:.2f} kg   (paper 14.9 kg)")
    print(f"  standing height   {standing_height(robot):.3f} m  (paper 0.887 m, without hair)")
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("look_up").id)
    mujoco.mj_forward(m, d)
    tau = d.qfrc_bias[robot.dof_ids(["neck_pitch"])[0]]
    print(f"  neck pitch gravity torque at look_up  {abs(tau):.2f} N m")
    print("  bodies:")
    for b in range(1, m.nbody):
        print(f"    {m.body(b).name:22s} {m.body_mass[b]:6.3f} kg")
    res = hold_stand_under_pd(robot)
    ok = res["max_height_change_m"] < 0.02 and res["final_tilt_deg"] < 10
    print(
        f"  PD holds stand 3 s: height change {100 * res['max_height_change_m']:.1f} cm, "
        f"tilt {res['final_tilt_deg']:.1f} deg -> {'OK' if ok else 'FAILED'}"
    )
    raise SystemExit(0 if ok else 1)


if __name__ == "__main__":
    main()
