"""Controllers: EP-tuned kinematic controller, torque controller with ESO, EP tuning."""
