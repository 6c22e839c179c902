"""ppc_ros: proximal planning and control of a skid-slipping UGV (Khan & Guivant 2022)."""

from ppc_ros.kernel_cache import ensure_fresh as _ensure_fresh_kernel_cache

_ensure_fresh_kernel_cache()  # before any kernel loads: a stale cached kernel gives other numbers
