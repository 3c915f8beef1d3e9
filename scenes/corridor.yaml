# Built-in scene "corridor": a long corridor, 12 x 1.8 m, for the capture on floor plans nobody
# tuned for: its seven tag36h11 fiducials alternate between the two long walls and close the two
# ends, so from most of the floor the tags ahead and behind lie near one line along the corridor.
format_version: 1
name: corridor
capabilities:
  dynamic: false
  fiducials: tag36h11
materials:
  plaster:
    diffuse: [0.74, 0.74, 0.72]
    texture:
      - {type: fbm, scale: 0.5, color: [0.6, 0.6, 0.6], weight: 0.6, octaves: 4, seed: 41}
      - {type: noise, scale: 0.005, color: [0.56, 0.56, 0.55], weight: 0.25, seed: 42}
  stone_floor:
    diffuse: [0.5, 0.48, 0.45]
    texture:
      - {type: checker, scale: 0.6, color: [0.4, 0.38, 0.35], weight: 0.6}
      - {type: fbm, scale: 0.04, color: [0.3, 0.3, 0.28], weight: 0.5, octaves: 3, seed: 43}
  ceiling_white:
    diffuse: [0.92, 0.92, 0.9]
    texture: {type: noise, scale: 0.05, color: [0.85, 0.85, 0.84], weight: 0.4, seed: 44}
rooms:
  - name: corridor
    floor: [[0, 0], [12, 0], [12, 1.8], [0, 1.8]]
    walls: {height: 2.5, material: plaster}
    floor_material: stone_floor
    ceiling_material: ceiling_white
fiducials:
  - {family: tag36h11, id: 0, position: [0, 0.9, 1.0], normal: [1, 0, 0], size: 0.2}
  - {family: tag36h11, id: 1, position: [1.5, 0, 0.9], normal: [0, 1, 0], size: 0.2}
  - {family: tag36h11, id: 2, position: [4.0, 1.8, 1.1], normal: [0, -1, 0], size: 0.2}
  - {family: tag36h11, id: 3, position: [6.5, 0, 0.9], normal: [0, 1, 0], size: 0.2}
  - {family: tag36h11, id: 4, position: [9.0, 1.8, 1.1], normal: [0, -1, 0], size: 0.2}
  - {family: tag36h11, id: 5, position: [10.5, 0, 0.9], normal: [0, 1, 0], size: 0.2}
  - {family: tag36h11, id: 6, position: [12, 0.9, 1.0], normal: [-1, 0, 0], size: 0.2}
lights:
  ambient: {color: [1, 1, 1], intensity: 0.14}
  sources:
    - {type: point, position: [2.0, 0.9, 2.4], color: [1, 0.97, 0.92], intensity: 3.0}
    - {type: point, position: [6.0, 0.9, 2.4], color: [1, 0.97, 0.92], intensity: 3.0}
    - {type: point, position: [10.0, 0.9, 2.4], color: [1, 0.97, 0.92], intensity: 3.0}
proxy:
  from_rooms: true
walkable:
  margin: 0.3
walk_path:
  speed: 0.3
  points: [[1.0, 0.9], [11.0, 0.9]]
