"""interrep-mjx: InterRep features and DAPG for dexterous grasping, batched on MJX/JAX.

Importing the package first pins a CPU-only process to one core (see
``interrep_mjx.platform``); import it before running any jax code.
"""

from interrep_mjx.platform import pin_cpu_if_needed as _pin

_pin()

__version__ = "0.1.0"
