format_version: 1
points: [[0, 0], [1, 2.5]]
