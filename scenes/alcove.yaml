# Built-in scene "alcove": a 5 x 4 m room with a 3 x 2 m alcove through a doorway in its east
# wall, for the capture on floor plans nobody tuned for: from the back of the alcove the walls
# hide every tag but the alcove's own one, so part of the floor has one tag in view. A pedestal
# stands free in the room.
format_version: 1
name: alcove
capabilities:
  dynamic: false
  fiducials: tag36h11
materials:
  wall_paint:
    diffuse: [0.72, 0.76, 0.8]
    texture:
      - {type: fbm, scale: 0.6, color: [0.6, 0.64, 0.68], weight: 0.6, octaves: 4, seed: 71}
      - {type: noise, scale: 0.004, color: [0.56, 0.6, 0.62], weight: 0.25, seed: 72}
  carpet:
    diffuse: [0.3, 0.36, 0.33]
    texture:
      - {type: checker, scale: 0.5, color: [0.24, 0.29, 0.26], weight: 0.8}
      - {type: fbm, scale: 0.03, color: [0.18, 0.22, 0.2], weight: 0.5, octaves: 3, seed: 73}
  ceiling_tile:
    diffuse: [0.9, 0.9, 0.9]
    texture: {type: checker, scale: 0.6, color: [0.82, 0.82, 0.82], weight: 0.5}
  marble:
    diffuse: [0.85, 0.84, 0.8]
    texture: {type: fbm, scale: 0.08, color: [0.7, 0.7, 0.68], weight: 0.5, octaves: 4, seed: 74}
    specular: {exponent: 80, strength: 0.3}
rooms:
  - name: room
    floor: [[0, 0], [5, 0], [5, 4], [0, 4]]
    walls: {height: 2.6, material: wall_paint}
    floor_material: carpet
    ceiling_material: ceiling_tile
    doorways:
      - {wall: 1, offset: 1.4, width: 1.2, height: 2.1}  # to the alcove, y 1.4-2.6
  - name: alcove
    floor: [[5, 1], [8, 1], [8, 3], [5, 3]]
    walls: {height: 2.4, material: wall_paint}
    floor_material: carpet
    ceiling_material: ceiling_tile
    doorways:
      - {wall: 3, offset: 0.4, width: 1.2, height: 2.1}  # to the room, y 2.6-1.4
fiducials:
  - {family: tag36h11, id: 0, position: [1.2, 0, 0.9], normal: [0, 1, 0], size: 0.2}
  - {family: tag36h11, id: 1, position: [3.5, 0, 1.1], normal: [0, 1, 0], size: 0.2}
  - {family: tag36h11, id: 2, position: [1.2, 4, 1.0], normal: [0, -1, 0], size: 0.2}
  - {family: tag36h11, id: 3, position: [3.5, 4, 0.8], normal: [0, -1, 0], size: 0.2}
  # the alcove's own, on its east wall
  - {family: tag36h11, id: 4, position: [8, 2.0, 0.9], normal: [-1, 0, 0], size: 0.2}
objects:
  - {name: pedestal, shape: box, position: [2.3, 2.0, 0], size: [0.5, 0.5, 1.0], material: marble}
lights:
  ambient: {color: [1, 1, 1], intensity: 0.14}
  sources:
    - {type: point, position: [2.5, 2.0, 2.5], color: [1, 0.97, 0.92], intensity: 5.0}
    - {type: point, position: [6.5, 2.0, 2.3], color: [1, 0.97, 0.92], intensity: 3.0}
proxy:
  from_rooms: true
  boxes:
    - {min: [2.05, 1.75, 0], max: [2.55, 2.25, 1.0]}
walkable:
  margin: 0.3
walk_path:
  speed: 0.3
  points: [[1.0, 1.2], [4.0, 2.0], [7.3, 2.0]]
