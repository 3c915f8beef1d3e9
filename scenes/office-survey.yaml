# A surveyed fiducial map (docs/fiducial-map.md): each tag's position and facing as
# measured, with the survey's stated 1-sigma accuracy.
format_version: 1
name: "office (simulated survey)"
scene: "office"
sigma_position_m: 0.01
sigma_normal_deg: 1
fiducials:
  - {family: tag36h11, id: 0, position: [1.0012, 0.0088, 0.8994], normal: [0.013245, 0.999832, 0.012651], size: 0.2}
  - {family: tag36h11, id: 1, position: [3.0028, 0.0143, 1.1024], normal: [0.007224, 0.999668, 0.024726], size: 0.2}
  - {family: tag36h11, id: 2, position: [3.9988, 1.5096, 0.9476], normal: [-0.999688, -0.024510, 0.004785], size: 0.2}
  - {family: tag36h11, id: 3, position: [2.9882, 2.9892, 1.0163], normal: [0.003397, -0.999966, 0.007515], size: 0.2}
  - {family: tag36h11, id: 4, position: [1.0066, 3.0059, 1.2117], normal: [-0.041169, -0.998917, 0.021691], size: 0.2}
  - {family: tag36h11, id: 5, position: [0.0023, 1.5091, 0.6959], normal: [0.999974, -0.006902, 0.001935], size: 0.2}
