# Built-in scene "collinear": a 5 x 4 m room whose four tag36h11 fiducials all hang on its south
# wall, for the capture on floor plans nobody tuned for: from the far side of the room they lie
# nearly on one line, and the bearings constrain the range to the wall far less than the
# position along it.
format_version: 1
name: collinear
capabilities:
  dynamic: false
  fiducials: tag36h11
materials:
  wall_paint:
    diffuse: [0.76, 0.78, 0.72]
    texture:
      - {type: fbm, scale: 0.6, color: [0.62, 0.66, 0.6], weight: 0.6, octaves: 4, seed: 51}
      - {type: noise, scale: 0.004, color: [0.58, 0.6, 0.56], weight: 0.25, seed: 52}
  carpet:
    diffuse: [0.38, 0.33, 0.3]
    texture:
      - {type: checker, scale: 0.5, color: [0.3, 0.26, 0.24], weight: 0.8}
      - {type: fbm, scale: 0.03, color: [0.22, 0.2, 0.18], weight: 0.5, octaves: 3, seed: 53}
  ceiling_tile:
    diffuse: [0.9, 0.9, 0.9]
    texture: {type: checker, scale: 0.6, color: [0.82, 0.82, 0.82], weight: 0.5}
rooms:
  - name: collinear
    floor: [[0, 0], [5, 0], [5, 4], [0, 4]]
    walls: {height: 2.6, material: wall_paint}
    floor_material: carpet
    ceiling_material: ceiling_tile
fiducials:
  - {family: tag36h11, id: 0, position: [0.8, 0, 0.9], normal: [0, 1, 0], size: 0.2}
  - {family: tag36h11, id: 1, position: [1.9, 0, 1.1], normal: [0, 1, 0], size: 0.2}
  - {family: tag36h11, id: 2, position: [3.1, 0, 0.9], normal: [0, 1, 0], size: 0.2}
  - {family: tag36h11, id: 3, position: [4.2, 0, 1.1], normal: [0, 1, 0], size: 0.2}
lights:
  ambient: {color: [1, 1, 1], intensity: 0.14}
  sources:
    - {type: point, position: [2.5, 2.0, 2.5], color: [1, 0.97, 0.92], intensity: 5.0}
proxy:
  from_rooms: true
walkable:
  margin: 0.3
walk_path:
  speed: 0.3
  points: [[2.5, 1.0], [2.5, 3.4], [1.0, 3.4]]
