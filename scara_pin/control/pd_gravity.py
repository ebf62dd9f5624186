"""PD + gravity compensation: u = Kp e + Kd de + G(q), G of the nominal model at the
measured q (a baseline beside the study's three)."""

from __future__ import annotations

from .law import ControllerLaw
from .pd import pd_law

CONTROLLER = ControllerLaw(
    name="pd-gravity", label="PD + G(q)", colour="tab:purple", equation="Kp e + Kd de + G(q)",
    law=pd_law, model="gravity")
