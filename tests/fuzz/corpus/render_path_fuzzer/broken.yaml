points: [[0, 0], [1]
