# A dynamic scene: a swaying torso on keys with a period, an arm riding on it, a spinning box.
format_version: 1
capabilities: {dynamic: true}
materials:
  white: {diffuse: [1, 1, 1], texture: {type: checker, scale: 0.1, color: [0.2, 0.2, 0.2]}}
rooms:
  - floor: [[-2, -2], [2, -2], [2, 2], [-2, 2]]
    walls: {height: 2.5, material: white}
    floor_material: white
    ceiling_material: white
objects:
  - name: torso
    shape: box
    size: [0.3, 0.2, 0.5]
    material: white
    motion:
      period: 2
      keys:
        - {t: 0, position: [0, 0, 0.8]}
        - {t: 1, position: [0.1, 0, 0.8], yaw: 20}
        - {t: 1.5, position: [0, 0, 0.8], quaternion: [1, 0, 0, 0]}
  - {name: arm, shape: cylinder, radius: 0.04, height: 0.3, material: white,
     position: [0.2, 0, 0.45], rotation: [180, 0, 0], motion: {parent: torso}}
  - {name: box, shape: box, size: [0.2, 0.2, 0.2], material: white, position: [1, 1, 0],
     motion: {spin: {axis: [0, 0, 1], rate: 60}}}
