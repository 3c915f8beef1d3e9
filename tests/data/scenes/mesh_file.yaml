# A mesh object read from an OBJ file next to the scene.
format_version: 1
materials:
  white: {diffuse: [1, 1, 1]}
rooms:
  - floor: [[0, 0], [4, 0], [4, 3], [0, 3]]
    walls: {height: 2.5, material: white}
    floor_material: white
    ceiling_material: white
objects:
  - {name: step, shape: mesh, position: [2, 1, 0], file: meshes/step.obj, material: white}
