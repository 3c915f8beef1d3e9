format_version: 1
materials: {m: {}}
rooms:
  - floor: [[0,0],[2,2],[2,0],[0,2]]
    walls: {height: -1, material: q}
