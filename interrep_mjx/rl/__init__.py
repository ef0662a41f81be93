"""Functional DAPG (NPG + demo term) and PPO in JAX."""
from interrep_mjx.rl.networks import Normalizer, make_networks
from interrep_mjx.rl.rollout import Observer, collect, gae
from interrep_mjx.rl.train import Demos, RunnerState, TrainFns, default_config, make_train

__all__ = ["Demos", "Normalizer", "Observer", "RunnerState", "TrainFns", "collect", "default_config", "gae",
           "make_networks", "make_train"]
