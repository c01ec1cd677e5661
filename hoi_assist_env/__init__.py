"""hoi-assist-env: a MuJoCo benchmark for anticipatory robotic assistance.

A scripted human avatar performs daily human-object interactions at a table; a mobile ABB
YuMi predicts the next ``<action, object>`` segment and fetches the object before it is
needed. See the README for the layers and the two commands that set everything up.
"""

__version__ = "0.1.0"
