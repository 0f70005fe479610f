"""001: belt grinding, sliding-mode iterative learning force control (law, passes, metrics)."""
