"""002: cooperative sanding, the controller, its automatic cycle, constraints and metrics."""
