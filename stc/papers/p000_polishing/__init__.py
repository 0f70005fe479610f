"""000: robotic polishing (surface treatment) with adaptive sliding-mode force control."""
