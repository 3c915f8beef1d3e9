# Built-in scene "l-room": one L-shaped room (7 x 7 m with a 4 x 4 m bite out of its north-east),
# for the capture on floor plans nobody tuned for: two of its eight tag36h11 fiducials hang on
# the walls of the inner corner, the cart starts 0.45 m from the west wall, a cabinet stands
# free in the south leg. Tags below eye height (the camera at ~1.6 m sees the lower hemisphere).
format_version: 1
name: l-room
capabilities:
  dynamic: false
  fiducials: tag36h11
materials:
  wall_paint:
    diffuse: [0.8, 0.77, 0.7]
    texture:
      - {type: fbm, scale: 0.7, color: [0.66, 0.62, 0.58], weight: 0.6, octaves: 4, seed: 31}
      - {type: noise, scale: 0.004, color: [0.6, 0.6, 0.56], weight: 0.25, seed: 32}
  linoleum:
    diffuse: [0.42, 0.4, 0.36]
    texture:
      - {type: checker, scale: 0.4, color: [0.3, 0.3, 0.27], weight: 0.7}
      - {type: fbm, scale: 0.05, color: [0.25, 0.24, 0.2], weight: 0.5, octaves: 3, seed: 33}
  ceiling_tile:
    diffuse: [0.9, 0.9, 0.9]
    texture: {type: checker, scale: 0.6, color: [0.82, 0.82, 0.82], weight: 0.5}
  steel_grey:
    diffuse: [0.45, 0.47, 0.5]
    texture: {type: noise, scale: 0.02, color: [0.38, 0.4, 0.42], weight: 0.5, seed: 34}
    specular: {exponent: 60, strength: 0.3}
rooms:
  - name: l-room
    floor: [[0, 0], [7, 0], [7, 3], [3, 3], [3, 7], [0, 7]]
    walls: {height: 2.6, material: wall_paint}
    floor_material: linoleum
    ceiling_material: ceiling_tile
fiducials:
  - {family: tag36h11, id: 0, position: [1.5, 0, 0.9], normal: [0, 1, 0], size: 0.2}
  - {family: tag36h11, id: 1, position: [5.5, 0, 1.1], normal: [0, 1, 0], size: 0.2}
  - {family: tag36h11, id: 2, position: [7, 1.5, 0.8], normal: [-1, 0, 0], size: 0.2}
  # the inner corner's walls
  - {family: tag36h11, id: 3, position: [5.0, 3, 1.0], normal: [0, -1, 0], size: 0.2}
  - {family: tag36h11, id: 4, position: [3, 5.0, 0.9], normal: [-1, 0, 0], size: 0.2}
  - {family: tag36h11, id: 5, position: [1.5, 7, 1.2], normal: [0, -1, 0], size: 0.2}
  - {family: tag36h11, id: 6, position: [0, 4.5, 0.8], normal: [1, 0, 0], size: 0.2}
  - {family: tag36h11, id: 7, position: [0, 1.5, 1.0], normal: [1, 0, 0], size: 0.2}
objects:
  - {name: cabinet, shape: box, position: [4.6, 1.6, 0], size: [0.8, 0.5, 1.2], material: steel_grey}
lights:
  ambient: {color: [1, 1, 1], intensity: 0.14}
  sources:
    - {type: point, position: [2.0, 1.5, 2.5], color: [1, 0.97, 0.92], intensity: 5.0}
    - {type: point, position: [1.5, 5.0, 2.5], color: [1, 0.97, 0.92], intensity: 4.0}
    - {type: point, position: [5.5, 1.5, 2.5], color: [1, 0.97, 0.92], intensity: 4.0}
proxy:
  from_rooms: true
  boxes:
    - {min: [4.2, 1.35, 0], max: [5.0, 1.85, 1.2]}
walkable:
  margin: 0.3
walk_path:
  speed: 0.3
  points: [[0.45, 2.2], [2.0, 2.2], [2.0, 5.5], [1.0, 6.0]]
