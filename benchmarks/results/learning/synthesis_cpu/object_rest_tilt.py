"""Does each object stand on the table by itself? Its collision hulls alone on a floor, 1 s, C MuJoCo
(interrep_mjx.assets.stability.rest_tilt): the tilt of its z axis.
  python object_rest_tilt.py embedded|grab   (grab: the 30 training objects of .grab; seconds on one core)"""
import sys
import numpy as np
from interrep_mjx.assets import load_objects
from interrep_mjx.assets.stability import rest_tilt
from interrep_mjx.experiments.table1 import split_objects

if __name__ == "__main__":
    objs = load_objects(None) if sys.argv[1] == "embedded" else load_objects(".grab", split_objects(".grab")[0])
    for a in objs:
        tilt = rest_tilt(a.hull_vertices, a.com, a.inertia, a.mass)
        print(f"{a.name:16s} hulls={a.num_hulls} extent={np.round(a.extent * 100, 1)} cm tilt_1s={tilt:5.1f} deg")
