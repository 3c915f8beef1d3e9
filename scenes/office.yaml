# Built-in scene "office": one small room, quick to render, for tests. Six tag36h11 fiducials on
# the walls below eye height (the camera at ~1.6 m sees the lower hemisphere), a desk and a
# cabinet that occlude, a polished brass plaque, one ceiling light.
format_version: 1
name: office
capabilities:
  dynamic: false
  fiducials: tag36h11
materials:
  wall_paint:
    diffuse: [0.78, 0.76, 0.7]
    texture:
      - {type: fbm, scale: 0.6, color: [0.66, 0.64, 0.6], weight: 0.6, octaves: 4, seed: 11}
      - {type: noise, scale: 0.004, color: [0.6, 0.6, 0.58], weight: 0.25, seed: 12}
  carpet:
    diffuse: [0.35, 0.38, 0.45]
    texture:
      - {type: checker, scale: 0.5, color: [0.28, 0.3, 0.36], weight: 0.8}
      - {type: fbm, scale: 0.03, color: [0.2, 0.22, 0.27], weight: 0.5, octaves: 3, seed: 13}
  ceiling_tile:
    diffuse: [0.9, 0.9, 0.9]
    texture: {type: checker, scale: 0.6, color: [0.82, 0.82, 0.82], weight: 0.5}
  desk_oak:
    diffuse: [0.55, 0.36, 0.2]
    texture: {type: wood, scale: 0.04, color: [0.38, 0.22, 0.1], aspect: 0.4, seed: 14}
    specular: {exponent: 40, strength: 0.15}
  steel_grey:
    diffuse: [0.45, 0.47, 0.5]
    texture: {type: noise, scale: 0.02, color: [0.38, 0.4, 0.42], weight: 0.5, seed: 15}
    specular: {exponent: 60, strength: 0.3}
  brass:
    diffuse: [0.45, 0.33, 0.12]
    specular: {exponent: 300, strength: 0.9}
rooms:
  - name: office
    floor: [[0, 0], [4, 0], [4, 3], [0, 3]]
    walls: {height: 2.6, material: wall_paint}
    floor_material: carpet
    ceiling_material: ceiling_tile
fiducials:
  - {family: tag36h11, id: 0, position: [1.0, 0, 0.9], normal: [0, 1, 0], size: 0.2}
  - {family: tag36h11, id: 1, position: [3.0, 0, 1.1], normal: [0, 1, 0], size: 0.2}
  - {family: tag36h11, id: 2, position: [4, 1.5, 0.8], normal: [-1, 0, 0], size: 0.2}
  - {family: tag36h11, id: 3, position: [3.0, 3, 1.0], normal: [0, -1, 0], size: 0.2}
  - {family: tag36h11, id: 4, position: [1.0, 3, 1.2], normal: [0, -1, 0], size: 0.2}
  - {family: tag36h11, id: 5, position: [0, 1.5, 0.7], normal: [1, 0, 0], size: 0.2}
objects:
  - {name: desk, shape: box, position: [3.2, 2.3, 0], size: [1.2, 0.7, 0.75], material: desk_oak}
  - {name: cabinet, shape: box, position: [0.4, 0.6, 0], size: [0.5, 0.6, 1.3], material: steel_grey}
  - {name: plaque, shape: box, position: [2.0, 0.011, 1.0], size: [0.5, 0.02, 0.3], material: brass, obstacle: false}
lights:
  ambient: {color: [1, 1, 1], intensity: 0.12}
  sources:
    - {type: point, position: [2.0, 1.5, 2.5], color: [1, 0.97, 0.92], intensity: 4.5}
proxy:
  from_rooms: true
  offset: [0.02, -0.015, 0]
  boxes:
    - {min: [2.57, 1.93, 0], max: [3.83, 2.67, 0.78]}
    - {min: [0.13, 0.28, 0], max: [0.67, 0.92, 1.33]}
walkable:
  margin: 0.3
walk_path:
  speed: 0.3
  points: [[1.2, 1.2], [2.2, 1.2], [2.2, 1.6], [1.2, 1.8], [1.0, 2.5]]
