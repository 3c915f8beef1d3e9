# The least a scene needs: one room and its materials.
format_version: 1
materials:
  white: {diffuse: [1, 1, 1]}
rooms:
  - floor: [[0, 0], [4, 0], [4, 3], [0, 3]]
    walls: {height: 2.5, material: white}
    floor_material: white
    ceiling_material: white
