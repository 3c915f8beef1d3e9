# Test scene: an L-shaped hall (concave) with an office in its notch, a doorway in the shared
# wall, fiducials of one family, objects of every shape, lights, a proxy and a walk path.
format_version: 1
name: l-hall
capabilities:
  dynamic: false
  fiducials: tag36h11
materials:
  plaster: {diffuse: [0.8, 0.8, 0.75]}
  oak:
    diffuse: [0.55, 0.35, 0.2]
    texture: {type: wood, scale: 0.05, color: [0.4, 0.25, 0.12], aspect: 0.3, seed: 3}
    specular: {exponent: 30, strength: 0.2}
  brick:
    diffuse: [0.6, 0.25, 0.2]
    texture:
      - {type: bricks, scale: 0.25, color: [0.85, 0.85, 0.8], mortar: 0.012, aspect: 0.5}
      - {type: fbm, scale: 0.02, color: [0.2, 0.1, 0.1], weight: 0.3, octaves: 5, lacunarity: 2.1, gain: 0.45, seed: 7}
  tiles:
    diffuse: [0.9, 0.9, 0.9]
    texture: [{type: checker, scale: 0.3, color: [0.1, 0.1, 0.1]}, {type: noise, scale: 0.01, weight: 0.1}]
  mirror: {diffuse: [0.05, 0.05, 0.05], mirror: 0.92}
rooms:
  - name: hall
    floor: [[0, 0], [6, 0], [6, 2], [2, 2], [2, 5], [0, 5]]
    walls: {height: 2.6, material: brick}
    floor_material: tiles
    ceiling_material: plaster
    doorways:
      - {wall: 2, offset: 1.5, width: 1.0, height: 2.1}
  - name: office
    floor: [[2, 2], [6, 2], [6, 5], [2, 5]]
    walls: {height: 2.4, material: plaster}
    floor_material: oak
    ceiling_material: plaster
fiducials:
  - {family: tag36h11, id: 0, position: [3, 0, 1.5], normal: [0, 1, 0], size: 0.16}
  - {family: tag36h11, id: 7, position: [6, 3.5, 1.2], normal: [-1, 0, 0], size: 0.2, mount: wall}
  - {family: tag36h11, id: 3, position: [1, 1, 2.5], quaternion: [0, 1, 0, 0], size: 0.1, mount: free}
objects:
  - {name: table, shape: box, position: [1, 4, 0], yaw: 90, size: [0.8, 0.6, 0.75], material: oak}
  - {name: ball, shape: sphere, position: [4, 4, 0.3], radius: 0.3, material: tiles}
  - {name: vase, shape: cylinder, position: [1, 4, 0.75], radius: 0.08, height: 0.3, material: mirror, close_up: true, obstacle: false}
  - name: wedge
    shape: mesh
    position: [5, 1, 0]
    quaternion: [1, 0, 0, 0]
    vertices: [[0, 0, 0], [0.4, 0, 0], [0, 0.4, 0], [0, 0, 0.4]]
    faces: [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]
    material: plaster
lights:
  ambient: {color: [1, 1, 1], intensity: 0.15}
  sources:
    - {type: point, position: [1, 1, 2.4], color: [1, 0.95, 0.9], intensity: 40}
    - {type: area, position: [4, 3.5, 2.39], normal: [0, 0, -1], size: [1.0, 0.5], intensity: 120}
proxy:
  from_rooms: true
  offset: [0.02, 0, 0]
  boxes:
    - {min: [0.7, 3.6, 0], max: [1.3, 4.4, 0.75]}
  polygons:
    - [[4, 4, 0], [4.3, 4, 0], [4.3, 4, 0.6], [4, 4, 0.6]]
walkable:
  margin: 0.25
walk_path:
  speed: 0.25
  points: [[0.5, 0.5], [5.5, 0.5], [4, 1.2], [4, 3.0], [3, 4.5]]
