# Built-in scene "stage", the dynamic scene: a 7 x 6 m room, 3 m high, with a dancer at the
# origin made of articulated parts (torso on keys; head, arms, forearms, hands and legs riding on
# it through parent chains), a textured box spinning on a pedestal, a mirror ball sliding back
# and forth on a rod from the ceiling, a glass ball (refractive) rolling in front of the dancer,
# and a few crates that stand still. Every surface is textured (bricks, wood, checker and noise) so optical flow has something to follow; no point
# moves faster than 0.9 m/s (the hands; scene_motion_test holds it under 1.2 m/s). The cameras
# stand about 3.5 m south of the dancer looking north, at 1.2 m: y in [-4, -2.5] is kept clear.
# No fiducials; capabilities.fiducials is left to follow the content, so a plan-fiducials copy
# of this scene stays valid.
format_version: 1
name: stage
capabilities:
  dynamic: true
  proxy: false
  close_up_objects: false
materials:
  brick_wall:
    diffuse: [0.62, 0.3, 0.2]
    texture:
      - {type: bricks, scale: 0.25, color: [0.84, 0.82, 0.76], mortar: 0.012, aspect: 0.3}
      - {type: fbm, scale: 0.03, color: [0.32, 0.15, 0.1], weight: 0.35, octaves: 4, seed: 71}
      - {type: fbm, scale: 0.8, color: [0.48, 0.22, 0.15], weight: 0.4, octaves: 3, seed: 72}
  stage_floor:
    diffuse: [0.6, 0.42, 0.24]
    texture:
      - {type: wood, scale: 0.04, color: [0.4, 0.25, 0.12], aspect: 0.5, seed: 73}
      - {type: checker, scale: 0.5, color: [0.5, 0.33, 0.17], weight: 0.5}
      - {type: noise, scale: 0.005, color: [0.45, 0.3, 0.16], weight: 0.2, seed: 74}
  ceiling_plaster:
    diffuse: [0.9, 0.9, 0.88]
    texture:
      - {type: fbm, scale: 0.7, color: [0.8, 0.8, 0.77], weight: 0.6, octaves: 4, seed: 75}
      - {type: checker, scale: 0.6, color: [0.84, 0.84, 0.82], weight: 0.3}
  # The dancer: a different colour and pattern on every part.
  costume_red:
    diffuse: [0.78, 0.14, 0.12]
    texture:
      - {type: checker, scale: 0.06, color: [0.95, 0.8, 0.2], weight: 0.7}
      - {type: noise, scale: 0.01, color: [0.5, 0.08, 0.08], weight: 0.3, seed: 76}
  skin:
    diffuse: [0.82, 0.6, 0.45]
    texture:
      - {type: noise, scale: 0.02, color: [0.68, 0.45, 0.32], weight: 0.6, seed: 77}
      - {type: checker, scale: 0.05, color: [0.9, 0.7, 0.55], weight: 0.3}
  sleeve_blue:
    diffuse: [0.14, 0.3, 0.82]
    texture:
      - {type: checker, scale: 0.04, color: [0.9, 0.92, 0.95], weight: 0.6}
      - {type: fbm, scale: 0.05, color: [0.08, 0.15, 0.5], weight: 0.3, octaves: 3, seed: 78}
  sleeve_green:
    diffuse: [0.2, 0.66, 0.26]
    texture:
      - {type: noise, scale: 0.015, color: [0.05, 0.3, 0.1], weight: 0.7, seed: 79}
      - {type: checker, scale: 0.05, color: [0.8, 0.9, 0.3], weight: 0.4}
  glove_yellow:
    diffuse: [0.92, 0.8, 0.18]
    texture: {type: checker, scale: 0.02, color: [0.9, 0.35, 0.1], weight: 0.8}
  trousers_purple:
    diffuse: [0.45, 0.2, 0.62]
    texture:
      - {type: checker, scale: 0.05, color: [0.2, 0.85, 0.85], weight: 0.6}
      - {type: fbm, scale: 0.1, color: [0.25, 0.1, 0.35], weight: 0.4, octaves: 4, seed: 80}
  # The props.
  toy_orange:
    diffuse: [0.95, 0.5, 0.1]
    texture:
      - {type: checker, scale: 0.075, color: [0.1, 0.2, 0.6]}
      - {type: fbm, scale: 0.02, color: [0.6, 0.25, 0.05], weight: 0.3, octaves: 3, seed: 81}
  pedestal_stone:
    diffuse: [0.7, 0.68, 0.63]
    texture:
      - {type: fbm, scale: 0.12, color: [0.45, 0.44, 0.4], weight: 0.6, octaves: 5, seed: 82}
      - {type: noise, scale: 0.004, color: [0.55, 0.54, 0.5], weight: 0.2, seed: 83}
  chrome:
    diffuse: [0.05, 0.05, 0.05]
    mirror: 0.8
  glass:
    diffuse: [0.85, 0.9, 0.88]
    specular: {exponent: 200, strength: 0.6}
    transparency: 0.85
    ior: 1.5
  steel_rod:
    diffuse: [0.5, 0.5, 0.52]
    texture: {type: noise, scale: 0.01, color: [0.35, 0.35, 0.37], weight: 0.5, seed: 84}
    specular: {exponent: 60, strength: 0.4}
  crate_wood:
    diffuse: [0.58, 0.4, 0.22]
    texture:
      - {type: wood, scale: 0.03, color: [0.38, 0.24, 0.11], aspect: 0.4, seed: 85}
      - {type: checker, scale: 0.25, color: [0.48, 0.32, 0.16], weight: 0.3}
rooms:
  - name: stage
    floor: [[-3.5, -4.5], [3.5, -4.5], [3.5, 1.5], [-3.5, 1.5]]
    walls: {height: 3.0, material: brick_wall}
    floor_material: stage_floor
    ceiling_material: ceiling_plaster
objects:
  # The dancer, 1.7 m: the torso sways 0.15 m either way along x and turns 25 degrees either
  # way, every 2 s; everything else rides on it. It faces south (-y), toward the cameras.
  - name: torso
    shape: box
    size: [0.36, 0.22, 0.6]
    material: costume_red
    motion:
      period: 2
      keys:
        - {t: 0.0, position: [0, 0, 0.85]}
        - {t: 0.5, position: [0.15, 0, 0.85], yaw: 25}
        - {t: 1.0, position: [0, 0, 0.85]}
        - {t: 1.5, position: [-0.15, 0, 0.85], yaw: -25}
  - {name: head, shape: sphere, radius: 0.11, material: skin, position: [0, 0, 0.73],
     motion: {parent: torso}}
  # Arms hang from the shoulders: rolled 180 degrees, a cylinder runs down from its origin.
  # They swing 40 degrees either way about x, in opposite phase and against the torso's turn;
  # the forearms, from the elbow 0.28 m down the upper arm, bend forward as their arm swings
  # back (which keeps the hands slow) and carry the hands.
  - name: right_upper_arm
    shape: cylinder
    radius: 0.045
    height: 0.28
    material: sleeve_blue
    motion:
      parent: torso
      period: 2
      keys:
        - {t: 0.0, position: [0.23, 0, 0.56], rotation: [180, 0, 0]}
        - {t: 0.5, position: [0.23, 0, 0.56], rotation: [140, 0, 0]}
        - {t: 1.0, position: [0.23, 0, 0.56], rotation: [180, 0, 0]}
        - {t: 1.5, position: [0.23, 0, 0.56], rotation: [220, 0, 0]}
  - name: right_forearm
    shape: cylinder
    radius: 0.04
    height: 0.26
    material: sleeve_green
    motion:
      parent: right_upper_arm
      period: 2
      keys:
        - {t: 0.0, position: [0, 0, 0.28], rotation: [-20, 0, 0]}
        - {t: 0.5, position: [0, 0, 0.28], rotation: [0, 0, 0]}
        - {t: 1.0, position: [0, 0, 0.28], rotation: [-20, 0, 0]}
        - {t: 1.5, position: [0, 0, 0.28], rotation: [-40, 0, 0]}
  - {name: right_hand, shape: sphere, radius: 0.05, material: glove_yellow,
     position: [0, 0, 0.3], motion: {parent: right_forearm}}
  - name: left_upper_arm
    shape: cylinder
    radius: 0.045
    height: 0.28
    material: sleeve_blue
    motion:
      parent: torso
      period: 2
      keys:
        - {t: 0.0, position: [-0.23, 0, 0.56], rotation: [180, 0, 0]}
        - {t: 0.5, position: [-0.23, 0, 0.56], rotation: [220, 0, 0]}
        - {t: 1.0, position: [-0.23, 0, 0.56], rotation: [180, 0, 0]}
        - {t: 1.5, position: [-0.23, 0, 0.56], rotation: [140, 0, 0]}
  - name: left_forearm
    shape: cylinder
    radius: 0.04
    height: 0.26
    material: sleeve_green
    motion:
      parent: left_upper_arm
      period: 2
      keys:
        - {t: 0.0, position: [0, 0, 0.28], rotation: [-20, 0, 0]}
        - {t: 0.5, position: [0, 0, 0.28], rotation: [-40, 0, 0]}
        - {t: 1.0, position: [0, 0, 0.28], rotation: [-20, 0, 0]}
        - {t: 1.5, position: [0, 0, 0.28], rotation: [0, 0, 0]}
  - {name: left_hand, shape: sphere, radius: 0.05, material: glove_yellow,
     position: [0, 0, 0.3], motion: {parent: left_forearm}}
  # Legs hang from the hips to just above the floor and step 10 degrees either way.
  - name: right_leg
    shape: cylinder
    radius: 0.07
    height: 0.83
    material: trousers_purple
    motion:
      parent: torso
      period: 2
      keys:
        - {t: 0.0, position: [0.1, 0, 0], rotation: [180, 0, 0]}
        - {t: 0.5, position: [0.1, 0, 0], rotation: [170, 0, 0]}
        - {t: 1.0, position: [0.1, 0, 0], rotation: [180, 0, 0]}
        - {t: 1.5, position: [0.1, 0, 0], rotation: [190, 0, 0]}
  - name: left_leg
    shape: cylinder
    radius: 0.07
    height: 0.83
    material: trousers_purple
    motion:
      parent: torso
      period: 2
      keys:
        - {t: 0.0, position: [-0.1, 0, 0], rotation: [180, 0, 0]}
        - {t: 0.5, position: [-0.1, 0, 0], rotation: [190, 0, 0]}
        - {t: 1.0, position: [-0.1, 0, 0], rotation: [180, 0, 0]}
        - {t: 1.5, position: [-0.1, 0, 0], rotation: [170, 0, 0]}
  # A box spinning at 60 degrees per second on a pedestal east of the dancer.
  - {name: pedestal, shape: box, position: [1.3, 0.6, 0], size: [0.4, 0.4, 0.8],
     material: pedestal_stone}
  - {name: spinning_box, shape: box, position: [1.3, 0.6, 0.8], size: [0.3, 0.3, 0.3],
     material: toy_orange, obstacle: false, motion: {spin: {axis: [0, 0, 1], rate: 60}}}
  # A mirror ball west of the dancer sliding 1.2 m along y and back every 3 s (0.8 m/s), hung
  # on a rod from the ceiling that rides with it.
  - name: mirror_ball
    shape: sphere
    radius: 0.2
    material: chrome
    motion:
      period: 3
      keys:
        - {t: 0.0, position: [-1.3, -0.5, 1.1]}
        - {t: 1.5, position: [-1.3, 0.7, 1.1]}
  - {name: rod, shape: cylinder, radius: 0.012, height: 1.7, material: steel_rod,
     position: [0, 0, 0.2], obstacle: false, motion: {parent: mirror_ball}}
  # A glass ball rolling slowly to and fro on a bench in front of the dancer (refraction: what
  # is seen through it moves against everything else).
  - {name: bench, shape: box, position: [-0.8, -0.7, 0], size: [0.8, 0.3, 0.6],
     material: pedestal_stone}
  - name: glass_ball
    shape: sphere
    radius: 0.14
    material: glass
    obstacle: false
    motion:
      period: 4
      keys:
        - {t: 0, position: [-1.0, -0.7, 0.741]}
        - {t: 2, position: [-0.6, -0.7, 0.741], rotation: [0, 160, 0]}
  # Crates that stand still, by the walls (none in y -4 to -2.5, the cameras' strip).
  - {name: crate_west, shape: box, position: [-2.7, 0.8, 0], yaw: 10, size: [0.6, 0.5, 0.5],
     material: crate_wood}
  - {name: crate_west_top, shape: box, position: [-2.7, 0.8, 0.5], yaw: -15,
     size: [0.4, 0.35, 0.35], material: crate_wood, obstacle: false}
  - {name: crate_east, shape: box, position: [2.75, 0.9, 0], size: [0.5, 0.5, 0.9],
     material: crate_wood}
  - {name: crate_south_west, shape: box, position: [-2.8, -1.7, 0], yaw: 30,
     size: [0.4, 0.6, 0.7], material: crate_wood}
lights:
  ambient: {color: [1, 1, 1], intensity: 0.15}
  sources:
    - {type: point, position: [0, -2.4, 2.8], color: [1, 0.97, 0.92], intensity: 6}
    - {type: point, position: [-1.8, -0.8, 2.8], color: [0.95, 0.97, 1], intensity: 4}
    - {type: area, position: [2.0, -0.5, 2.98], normal: [0, 0, -1], size: [1.0, 0.6],
       intensity: 6}
walkable:
  margin: 0.3
