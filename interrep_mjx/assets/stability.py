"""Does an object stand on the table by itself? C MuJoCo on the object's collision hulls alone.

The env places every object with its lowest point on the table, in its mesh's own orientation. A
mesh that stands can lose its footprint when its pieces are cut to a few vertices (a bottle's base
ring becomes a point or two near its axis) and then topples by itself before the hand arrives."""

from __future__ import annotations

import mujoco
import numpy as np


def rest_tilt(hull_vertices: tuple[np.ndarray, ...], com: np.ndarray, inertia: np.ndarray, mass: float,
              seconds: float = 1.0, friction: float = 1.0) -> float:
    """Tilt [deg] of the object's z axis from vertical after ``seconds`` on a floor, released at rest
    with its lowest point on it. hull_vertices: per piece (V_i, 3) [m], object frame; com (3,) [m];
    inertia (3, 3) about the com [kg m^2]; mass [kg]."""
    assets = "".join(f'<mesh name="h{i}" vertex="{" ".join(map(str, np.ravel(v)))}"/>'
                     for i, v in enumerate(hull_vertices))
    geoms = "".join(f'<geom type="mesh" mesh="h{i}" mass="0" friction="{friction} 0.5 0.01"/>'
                    for i in range(len(hull_vertices)))
    i = inertia
    xml = f"""<mujoco><option timestep="0.002"/><asset>{assets}</asset><worldbody>
      <geom type="plane" size="1 1 0.1" friction="{friction} 0.5 0.01"/>
      <body><freejoint/>
        <inertial pos="{' '.join(map(str, com))}" mass="{mass}"
                  fullinertia="{i[0, 0]} {i[1, 1]} {i[2, 2]} {i[0, 1]} {i[0, 2]} {i[1, 2]}"/>{geoms}
      </body></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=int(round(seconds / model.opt.timestep)))
    _, x, y, _ = data.qpos[3:7]
    return float(np.degrees(np.arccos(np.clip(1 - 2 * (x * x + y * y), -1.0, 1.0))))
