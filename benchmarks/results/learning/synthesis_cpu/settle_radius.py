"""The scripted grasp with the lift's integral term engaged within SETTLE_RADIUS [m] (default 0.1) of the target
instead of the script's phases["settle_radius"] (0.1 since 2026-12-21, 0.05 before): the arm keeps rising after an
object that lags 5-10 cm (SETTLE_RADIUS=0.05: the old default).
  python settle_radius.py trace [SOURCE NAME:Z,...]      per-step trace of grab4_tilt_trace.py with it
  python settle_radius.py --out X.npz --objects ...       demos.synthesize (its flags) with it"""
import os

import interrep_mjx.demos.scripted as scripted
from script_variants import main


class SettleRadius(scripted.ScriptedGrasp):
    def __init__(self, env):
        super().__init__(env)
        self.phases = dict(self.phases, settle_radius=float(os.environ.get("SETTLE_RADIUS", 0.1)))


if __name__ == "__main__":
    main(SettleRadius)
