"""``python -m olaf.runtime.show_report``: the show functions' linkages, the fit errors of their
maps and the jaw feedforward study, as docs/runtime.md reports them."""

from __future__ import annotations

import math

import numpy as np

from olaf.robot import load_robot
from olaf.runtime.jaw_bench import jaw_study
from olaf.runtime.linkages import ARM_LINKAGE, EYE_PITCH_LINKAGE, EYELID_LINKAGE, JAW_LINKAGE
from olaf.runtime.mechanisms import upper_jaw_angle
from olaf.runtime.show_maps import (
    REPORTED_FIT_ERROR,
    fit_report,
    fit_show_maps,
    grid_samples,
    region_from_robot,
)


def main() -> None:
    robot = load_robot()
    region = region_from_robot(robot)
    deg = math.degrees
    print("Arm: spherical 5-bar (left; the right one is its mirror image)")
    for k, v in ARM_LINKAGE.link_arcs().items():
        print(
            f"  {k:16s} {deg(v):6.1f} deg   ({1e3 * ARM_LINKAGE.radius * v:5.1f} mm on a "
            f"{1e3 * ARM_LINKAGE.radius:.0f} mm sphere)"
        )
    f = grid_samples(region, ("left_shoulder_swing", "left_shoulder_pitch"), 41)
    _, a2 = ARM_LINKAGE.actuator(f[:, 0], f[:, 1])
    fk, ik = ARM_LINKAGE.transmission(f[:, 0], f[:, 1], a2)
    print(
        f"  actuator 2 over the region: {deg(a2.min()):.0f} .. {deg(a2.max()):.0f} deg; "
        f"transmission min |dc/dp| {fk.min():.2f}, |dc/da2| {ik.min():.2f}"
    )
    for link, name in ((EYE_PITCH_LINKAGE, "eye_pitch"), (EYELID_LINKAGE, "eyelid")):
        phi = np.linspace(*region[name], 201)
        th = link.actuator(phi)
        mu = np.degrees(link.transmission_angle(th, phi))
        print(
            f"{name}: 4-bar crank {1e3 * link.crank:.0f} mm, coupler {1e3 * link.coupler:.1f} mm,"
            f" rocker {1e3 * link.rocker:.0f} mm, ground {1e3 * np.hypot(*link.input_pivot):.1f}"
            f" mm; actuator {deg(th.min()):.1f} .. {deg(th.max()):.1f} deg; transmission "
            f"{mu.min():.0f} .. {mu.max():.0f} deg"
        )
    q = np.linspace(0.0, 0.6, 61)
    up = upper_jaw_angle(q)
    print(
        f"jaw: lower jaw direct; upper jaw 4-bar (crank {1e3 * JAW_LINKAGE.crank:.0f} mm, coupler "
        f"{1e3 * JAW_LINKAGE.coupler:.1f} mm, rocker {1e3 * JAW_LINKAGE.rocker:.0f} mm): lifts "
        f"{deg(up[-1]):.1f} deg at {deg(q[-1]):.0f} deg of opening"
    )
    maps = fit_show_maps(region)
    print("Fit errors over the whole functional region (grid, edges included), deg:")
    print(f"  {'map':10s} {'act max':>8s} {'act rms':>8s} {'func max':>9s} {'func rms':>9s}")
    for name, e in fit_report(maps).items():
        print(
            f"  {name:10s} {deg(e.actuator_max):8.3f} {deg(e.actuator_rms):8.3f} "
            f"{deg(e.functional_max):9.3f} {deg(e.functional_rms):9.3f}"
            f"   (reported bound {deg(REPORTED_FIT_ERROR[name]):.2f})"
        )
    print(
        f"  eye_pitch a = {maps.eye_pitch.coef[0]:+.4f} + {maps.eye_pitch.coef[1]:.4f} phi; "
        f"eyelid a = {maps.eyelid.coef[0]:+.4f} + {maps.eyelid.coef[1]:.4f} phi"
    )
    j = jaw_study(robot)
    ff = j["feedforward"]
    print(
        f"Jaw feedforward from {len(j['q'])} held angles: tau_ff = {ff.c0:+.4f} {ff.c1:+.4f} q "
        f"{ff.c_cos:+.4f} cos q  N m (fit rms {1e3 * j['fit_rms']:.1f} mN m over "
        f"{np.ptp(j['tau']):.3f} N m of range)"
    )
    print(
        f"  tracking the spoken line: rms {deg(j['rms_pd']):.2f} -> {deg(j['rms_ff']):.2f} deg, "
        f"max {deg(j['max_pd']):.2f} -> {deg(j['max_ff']):.2f} deg with the feedforward"
    )


if __name__ == "__main__":
    main()
