"""Render Olaf at `stand` for docs/robot.md: the costume view, and a see-through view of the
asymmetric legs under the skirt.  MUJOCO_GL=egl python scripts/render_robot.py"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import matplotlib.pyplot as plt  # noqa: E402
import mujoco  # noqa: E402

from olaf.paths import REPO_ROOT  # noqa: E402
from olaf.robot import load_robot  # noqa: E402

OUT = REPO_ROOT / "docs" / "figures" / "olaf_model.png"


def render(model, data, azimuth, elevation, see_through=False, size=(640, 480)):
    m = model
    rgba = m.geom_rgba.copy()
    mat_rgba = m.mat_rgba.copy()
    if see_through:
        for name in ("skirt", "upper_body"):
            g = m.geom(name).id
            m.geom_matid[g] = -1
            m.geom_rgba[g] = [0.85, 0.9, 1.0, 0.18]
    cam = mujoco.MjvCamera()
    cam.lookat[:] = [0.0, 0.0, 0.44]
    cam.distance, cam.azimuth, cam.elevation = 1.9, azimuth, elevation
    opt = mujoco.MjvOption()
    opt.geomgroup[:] = [1, 1, 1, 1 if see_through else 0, 0, 0]
    with mujoco.Renderer(m, size[1], size[0]) as r:
        r.update_scene(data, camera=cam, scene_option=opt)
        img = r.render()
    m.geom_rgba[:] = rgba
    m.mat_rgba[:] = mat_rgba
    if see_through:
        for name in ("skirt", "upper_body"):
            m.geom_matid[m.geom(name).id] = m.mat("snow").id
    return img


def main():
    robot = load_robot()
    m = robot.model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("stand").id)
    mujoco.mj_forward(m, d)
    views = [
        ("front, costume shells", 180, -8, False),
        ("three-quarter, costume shells", 135, -12, False),
        ("side, see-through: left knee forward", 90, -5, True),
        ("three-quarter, see-through", 225, -12, True),
    ]
    fig, axes = plt.subplots(1, len(views), figsize=(4 * len(views), 3.6))
    for ax, (title, az, el, st) in zip(axes, views, strict=True):
        ax.imshow(render(m, d, az, el, st)[40:-20, 120:-120])
        ax.set_title(title, fontsize=10)
        ax.axis("off")
    fig.suptitle(
        f"Olaf at 'stand': {robot.total_mass:.1f} kg, {len(robot.joint_names)} actuated DoF",
        fontsize=12,
    )
    fig.tight_layout()
    OUT.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(OUT, dpi=110)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    import argparse

    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args()
    main()
