"""The scripted grasp whose lift integral also waits for the object to be still: phases["settle_speed"] set
to SETTLE_SPEED [m/s] (default 0.05; the script's default is no such limit). At 10 cm from the target the
stock integral winds up while a light object still rises and lifts it past the target (the test suite's
sphere by 4 cm); an object that slips in the hand stalls, and the integral still engages for it.
  python settle_still.py trace [SOURCE NAME:Z,...]      per-step trace of grab4_tilt_trace.py with it
  python settle_still.py --out X.npz --objects ...       demos.synthesize (its flags) with it"""
import os

import interrep_mjx.demos.scripted as scripted
from script_variants import main


class SettleStill(scripted.ScriptedGrasp):
    def __init__(self, env):
        super().__init__(env)
        self.phases = dict(self.phases, settle_speed=float(os.environ.get("SETTLE_SPEED", 0.05)))


if __name__ == "__main__":
    main(SettleStill)
