# Built-in scene "facing": a 6 x 3 m room with only two tag36h11 fiducials, one on each end wall,
# facing each other, for the capture on floor plans nobody tuned for: from every point on the
# line between them their bearings are 180 degrees apart, and near either end the far tag is a
# few pixels across, so the near tag's corners carry the fix. The cart starts midway, where both
# are in view (from nearer an end, one tag's corners through the mirror's nominal spec are too
# vague for a first fix).
format_version: 1
name: facing
capabilities:
  dynamic: false
  fiducials: tag36h11
materials:
  wall_paint:
    diffuse: [0.8, 0.74, 0.7]
    texture:
      - {type: fbm, scale: 0.6, color: [0.68, 0.6, 0.58], weight: 0.6, octaves: 4, seed: 61}
      - {type: noise, scale: 0.004, color: [0.62, 0.58, 0.56], weight: 0.25, seed: 62}
  parquet:
    diffuse: [0.55, 0.4, 0.26]
    texture: {type: wood, scale: 0.05, color: [0.4, 0.27, 0.15], aspect: 0.3, seed: 63}
  ceiling_tile:
    diffuse: [0.9, 0.9, 0.9]
    texture: {type: checker, scale: 0.6, color: [0.82, 0.82, 0.82], weight: 0.5}
rooms:
  - name: facing
    floor: [[0, 0], [6, 0], [6, 3], [0, 3]]
    walls: {height: 2.6, material: wall_paint}
    floor_material: parquet
    ceiling_material: ceiling_tile
fiducials:
  - {family: tag36h11, id: 0, position: [0, 1.5, 0.9], normal: [1, 0, 0], size: 0.2}
  - {family: tag36h11, id: 1, position: [6, 1.5, 1.0], normal: [-1, 0, 0], size: 0.2}
lights:
  ambient: {color: [1, 1, 1], intensity: 0.14}
  sources:
    - {type: point, position: [3.0, 1.5, 2.5], color: [1, 0.97, 0.92], intensity: 5.0}
proxy:
  from_rooms: true
walkable:
  margin: 0.3
walk_path:
  speed: 0.3
  points: [[3.0, 1.5], [4.8, 1.5], [1.2, 1.5]]
