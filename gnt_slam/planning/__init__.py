"""Planning: occupancy grid from the estimated map, Dijkstra paths, pure pursuit, navigator,
frontiers."""
