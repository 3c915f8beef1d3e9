# A room with a dense capture area, one area off the floor and one that is not simple.
format_version: 1
materials:
  white: {diffuse: [1, 1, 1]}
rooms:
  - floor: [[0, 0], [4, 0], [4, 3], [0, 3]]
    walls: {height: 2.5, material: white}
    floor_material: white
    ceiling_material: white
dense_capture:
  - {name: corner, area: [[0.5, 0.5], [2, 0.5], [2, 1.5], [0.5, 1.5]], row_spacing: 0.05}
  - {name: outside, area: [[10, 10], [11, 10], [11, 11]]}
  - {name: bow, area: [[0, 0], [1, 1], [1, 0], [0, 1]], row_spacing: 0.001}
