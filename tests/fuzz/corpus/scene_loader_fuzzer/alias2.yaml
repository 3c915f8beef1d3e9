format_version: 1
materials: {m: {diffuse: [1,1,1]}}
rooms:
  - &r {floor: [[0,0],[1,0],[0,1]], walls: {height: 2, material: m}, floor_material: m, ceiling_material: m, doorways: [*r]}
