walk_path:
  speed: 0.5
  points: [[0, 0], [1, 0], [1, 1]]
