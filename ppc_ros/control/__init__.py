"""Controllers: EP-tuned kinematic controller, torque controller with ESO, EP tuning.

Public API: :class:`TrackingController`, :class:`ControllerSettings`, :class:`ControlOutput`;
references in :mod:`ppc_ros.control.reference`, tuning in :mod:`ppc_ros.control.tuning`,
the in-process tracking loop in :mod:`ppc_ros.control.closed_loop`, the best tracking-error
spread any controller can reach under a constant lateral skid in
:mod:`ppc_ros.control.skid_bound`.
"""

from ppc_ros.control.controller import ControlOutput, TrackingController
from ppc_ros.control.settings import ControllerSettings

__all__ = ['ControlOutput', 'ControllerSettings', 'TrackingController']
