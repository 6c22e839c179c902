"""ppc_ros: proximal planning and control of a skid-slipping UGV (Khan & Guivant 2022)."""
