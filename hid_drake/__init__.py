"""hid_drake: hierarchical inverse dynamics control on Drake.

Implements Herzog, Righetti, Grimminger, Pastor, Schaal, "Experiments with a
hierarchical inverse dynamics controller on a torque-controlled humanoid",
ICRA 2014.
"""

__version__ = "0.1.0"
