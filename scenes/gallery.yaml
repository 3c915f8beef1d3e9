# Built-in scene "gallery", the demo's default: a hall and a cabinet joined by a doorway, and a
# corridor along the hall's north side reached through two doorways (a loop), about 40 m2
# walkable in a concave floor plan. 21 tag36h11 fiducials hang on the walls at 0.7-1.2 m, below
# the catadioptric camera's eye height, facing into their rooms. Textures at several scales, a
# polished brass plaque and a wall mirror for view-dependent effects, pedestals and a column that
# occlude. The proxy is the rooms' walls and boxes for the obstacles, shifted by a few
# centimetres on purpose (the host registers images against it, so it must not be exact).
format_version: 1
name: gallery
capabilities:
  dynamic: false
  fiducials: tag36h11
  close_up_objects: true
materials:
  plaster:
    diffuse: [0.82, 0.8, 0.74]
    texture:
      - {type: fbm, scale: 0.8, color: [0.7, 0.68, 0.62], weight: 0.7, octaves: 4, seed: 1}
      - {type: fbm, scale: 0.05, color: [0.74, 0.72, 0.66], weight: 0.4, octaves: 3, seed: 2}
      - {type: noise, scale: 0.003, color: [0.66, 0.65, 0.6], weight: 0.3, seed: 3}
  gallery_red:
    diffuse: [0.55, 0.16, 0.14]
    texture:
      - {type: fbm, scale: 0.5, color: [0.42, 0.1, 0.1], weight: 0.6, octaves: 5, seed: 4}
      - {type: noise, scale: 0.005, color: [0.6, 0.22, 0.18], weight: 0.3, seed: 5}
  brick:
    diffuse: [0.6, 0.27, 0.18]
    texture:
      - {type: bricks, scale: 0.24, color: [0.82, 0.8, 0.74], mortar: 0.012, aspect: 0.3}
      - {type: fbm, scale: 0.03, color: [0.3, 0.14, 0.1], weight: 0.35, octaves: 4, lacunarity: 2.1, gain: 0.5, seed: 6}
      - {type: fbm, scale: 0.9, color: [0.45, 0.2, 0.14], weight: 0.4, octaves: 3, seed: 7}
  marble_tiles:
    diffuse: [0.86, 0.85, 0.82]
    texture:
      - {type: checker, scale: 0.5, color: [0.25, 0.25, 0.27]}
      - {type: fbm, scale: 0.12, color: [0.6, 0.6, 0.62], weight: 0.45, octaves: 6, gain: 0.6, seed: 8}
      - {type: noise, scale: 0.004, color: [0.5, 0.5, 0.5], weight: 0.15, seed: 9}
  parquet:
    diffuse: [0.6, 0.4, 0.22]
    texture:
      - {type: wood, scale: 0.035, color: [0.4, 0.24, 0.11], aspect: 0.5, seed: 10}
      - {type: checker, scale: 0.4, color: [0.5, 0.32, 0.16], weight: 0.5}
  stone_floor:
    diffuse: [0.55, 0.54, 0.5]
    texture:
      - {type: bricks, scale: 0.6, color: [0.3, 0.3, 0.28], mortar: 0.008, aspect: 1.0}
      - {type: fbm, scale: 0.2, color: [0.45, 0.44, 0.4], weight: 0.6, octaves: 5, seed: 11}
  ceiling_white:
    diffuse: [0.92, 0.92, 0.9]
    texture: {type: fbm, scale: 1.0, color: [0.85, 0.85, 0.83], weight: 0.5, octaves: 3, seed: 12}
  pedestal_white:
    diffuse: [0.9, 0.9, 0.88]
    texture: {type: noise, scale: 0.01, color: [0.8, 0.8, 0.78], weight: 0.3, seed: 13}
    specular: {exponent: 20, strength: 0.1}
  column_stone:
    diffuse: [0.7, 0.68, 0.62]
    texture:
      - {type: fbm, scale: 0.15, color: [0.5, 0.48, 0.44], weight: 0.5, octaves: 5, seed: 14}
      - {type: wood, scale: 0.3, color: [0.6, 0.58, 0.53], aspect: 0.8, weight: 0.4, seed: 15}
  bronze:
    diffuse: [0.4, 0.28, 0.15]
    texture: {type: fbm, scale: 0.04, color: [0.25, 0.3, 0.2], weight: 0.4, octaves: 4, seed: 16}
    specular: {exponent: 80, strength: 0.5}
  brass_polished:
    diffuse: [0.42, 0.31, 0.1]
    specular: {exponent: 400, strength: 0.95}
  mirror_glass:
    diffuse: [0.04, 0.04, 0.04]
    mirror: 0.9
  frame_wood:
    diffuse: [0.3, 0.18, 0.08]
    texture: {type: wood, scale: 0.02, color: [0.2, 0.11, 0.05], aspect: 0.3, seed: 17}
rooms:
  - name: hall
    floor: [[0, 0], [7, 0], [7, 5], [0, 5]]
    walls: {height: 3.0, material: gallery_red}
    floor_material: marble_tiles
    ceiling_material: ceiling_white
    doorways:
      - {wall: 1, offset: 1.5, width: 1.2, height: 2.2}  # to the cabinet, y 1.5-2.7
      - {wall: 2, offset: 0.8, width: 1.2, height: 2.2}  # to the corridor, x 6.2-5.0
      - {wall: 2, offset: 4.5, width: 1.2, height: 2.2}  # to the corridor, x 2.5-1.3
  - name: cabinet
    floor: [[7, 0.5], [11, 0.5], [11, 4.5], [7, 4.5]]
    walls: {height: 2.6, material: plaster}
    floor_material: parquet
    ceiling_material: ceiling_white
  - name: corridor
    floor: [[0, 5], [7, 5], [7, 6.5], [0, 6.5]]
    walls: {height: 2.5, material: brick}
    floor_material: stone_floor
    ceiling_material: ceiling_white
fiducials:
  # hall, south wall (y = 0)
  - {family: tag36h11, id: 0, position: [1.0, 0, 0.9], normal: [0, 1, 0], size: 0.2}
  - {family: tag36h11, id: 1, position: [2.3, 0, 1.1], normal: [0, 1, 0], size: 0.2}
  - {family: tag36h11, id: 2, position: [4.8, 0, 0.8], normal: [0, 1, 0], size: 0.2}
  - {family: tag36h11, id: 3, position: [6.2, 0, 1.0], normal: [0, 1, 0], size: 0.2}
  # hall, west wall (x = 0)
  - {family: tag36h11, id: 4, position: [0, 1.2, 1.2], normal: [1, 0, 0], size: 0.2}
  - {family: tag36h11, id: 5, position: [0, 2.5, 0.8], normal: [1, 0, 0], size: 0.2}
  - {family: tag36h11, id: 6, position: [0, 3.8, 1.0], normal: [1, 0, 0], size: 0.2}
  # hall, east wall (x = 7) either side of the cabinet doorway
  - {family: tag36h11, id: 7, position: [7, 0.7, 1.1], normal: [-1, 0, 0], size: 0.2}
  - {family: tag36h11, id: 8, position: [7, 3.9, 0.9], normal: [-1, 0, 0], size: 0.2}
  # hall, north wall (y = 5) between the corridor doorways
  - {family: tag36h11, id: 9, position: [3.75, 5, 1.0], normal: [0, -1, 0], size: 0.2}
  # cabinet
  - {family: tag36h11, id: 10, position: [8.0, 0.5, 1.0], normal: [0, 1, 0], size: 0.2}
  - {family: tag36h11, id: 11, position: [10.0, 0.5, 0.8], normal: [0, 1, 0], size: 0.2}
  - {family: tag36h11, id: 12, position: [11, 1.2, 1.1], normal: [-1, 0, 0], size: 0.2}
  - {family: tag36h11, id: 13, position: [11, 4.0, 0.9], normal: [-1, 0, 0], size: 0.2}
  - {family: tag36h11, id: 14, position: [9.8, 4.5, 1.2], normal: [0, -1, 0], size: 0.2}
  - {family: tag36h11, id: 15, position: [8.2, 4.5, 0.7], normal: [0, -1, 0], size: 0.2}
  # corridor
  - {family: tag36h11, id: 16, position: [1.0, 6.5, 0.9], normal: [0, -1, 0], size: 0.2}
  - {family: tag36h11, id: 17, position: [3.5, 6.5, 1.1], normal: [0, -1, 0], size: 0.2}
  - {family: tag36h11, id: 18, position: [6.0, 6.5, 0.8], normal: [0, -1, 0], size: 0.2}
  - {family: tag36h11, id: 19, position: [0, 5.75, 1.0], normal: [1, 0, 0], size: 0.2}
  - {family: tag36h11, id: 20, position: [7, 5.75, 1.0], normal: [-1, 0, 0], size: 0.2}
objects:
  - {name: pedestal_west, shape: box, position: [2.3, 2.6, 0], size: [0.5, 0.5, 1.0], material: pedestal_white}
  - {name: bronze_bust, shape: sphere, position: [2.3, 2.6, 1.2], radius: 0.2, material: bronze, close_up: true, obstacle: false}
  - {name: pedestal_east, shape: box, position: [4.9, 3.2, 0], yaw: 30, size: [0.45, 0.45, 0.9], material: pedestal_white}
  - {name: urn, shape: cylinder, position: [4.9, 3.2, 0.9], radius: 0.12, height: 0.35, material: bronze, close_up: true, obstacle: false}
  - {name: column, shape: cylinder, position: [3.6, 1.3, 0], radius: 0.2, height: 3.0, material: column_stone}
  - {name: brass_plaque, shape: box, position: [3.5, 0.011, 0.8], size: [0.6, 0.02, 0.4], material: brass_polished, obstacle: false}
  - {name: mirror, shape: box, position: [10.985, 2.5, 0.5], size: [0.02, 1.2, 1.4], material: mirror_glass, obstacle: false}
  - {name: mirror_frame, shape: box, position: [10.995, 2.5, 0.44], size: [0.01, 1.32, 1.52], material: frame_wood, obstacle: false}
  - {name: display_case, shape: box, position: [9.0, 1.2, 0], size: [0.8, 0.45, 0.95], material: frame_wood}
  - name: sculpture
    shape: mesh
    position: [9.0, 1.2, 0.95]
    yaw: 20
    vertices: [[-0.15, -0.12, 0], [0.15, -0.12, 0], [0, 0.14, 0], [0.02, 0, 0.35]]
    faces: [[0, 2, 1], [0, 1, 3], [1, 2, 3], [2, 0, 3]]
    material: bronze
    obstacle: false
lights:
  ambient: {color: [1, 1, 1], intensity: 0.12}
  sources:
    - {type: point, position: [3.5, 2.5, 2.85], color: [1, 0.96, 0.9], intensity: 7}
    - {type: point, position: [9.0, 2.5, 2.45], color: [0.95, 0.97, 1], intensity: 4.5}
    - {type: area, position: [3.5, 5.75, 2.48], normal: [0, 0, -1], size: [1.2, 0.4], intensity: 7}
proxy:
  from_rooms: true
  offset: [0.03, -0.02, 0.01]
  boxes:
    - {min: [2.02, 2.33, 0], max: [2.61, 2.9, 1.03]}   # pedestal_west and bust
    - {min: [4.55, 2.85, 0], max: [5.27, 3.56, 1.2]}   # pedestal_east and urn
    - {min: [3.37, 1.08, 0], max: [3.85, 1.55, 3.0]}   # column
    - {min: [8.57, 0.95, 0], max: [9.44, 1.46, 1.3]}   # display case and sculpture
walkable:
  margin: 0.3
# The cabinet, where the walk path turns, captured again at the paper's density (rows 5 cm apart)
# after the building's own rows: the demo's dense part.
dense_capture:
  - {name: cabinet, area: [[7.8, 2.0], [10.0, 2.0], [10.0, 3.3], [7.8, 3.3]], row_spacing: 0.05}
walk_path:
  speed: 0.3
  points: [[1.2, 1.2], [3.0, 0.6], [5.8, 1.0], [5.8, 2.1], [8.0, 2.1], [9.8, 2.4], [9.8, 3.8],
           [8.0, 3.4], [6.2, 2.3], [5.6, 4.0], [5.6, 5.75], [1.9, 5.75], [1.9, 4.0], [1.2, 1.2]]
