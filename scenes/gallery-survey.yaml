# A surveyed fiducial map (docs/fiducial-map.md): each tag's position and facing as
# measured, with the survey's stated 1-sigma accuracy.
format_version: 1
name: "gallery (simulated survey)"
scene: "gallery"
sigma_position_m: 0.01
sigma_normal_deg: 1
fiducials:
  - {family: tag36h11, id: 0, position: [0.9935, -0.0086, 0.9012], normal: [-0.011772, 0.999577, 0.026596], size: 0.2}
  - {family: tag36h11, id: 1, position: [2.2937, 0.0091, 1.0950], normal: [0.030445, 0.999531, 0.003362], size: 0.2}
  - {family: tag36h11, id: 2, position: [4.7812, -0.0085, 0.8098], normal: [0.007089, 0.999894, 0.012695], size: 0.2}
  - {family: tag36h11, id: 3, position: [6.2135, 0.0102, 0.9966], normal: [0.008396, 0.999708, -0.022671], size: 0.2}
  - {family: tag36h11, id: 4, position: [0.0039, 1.2070, 1.1761], normal: [0.999748, -0.021902, 0.004932], size: 0.2}
  - {family: tag36h11, id: 5, position: [0.0053, 2.4967, 0.8085], normal: [0.999976, -0.006880, -0.000293], size: 0.2}
  - {family: tag36h11, id: 6, position: [0.0067, 3.8000, 1.0009], normal: [0.999996, 0.002950, 0.000486], size: 0.2}
  - {family: tag36h11, id: 7, position: [7.0038, 0.5278, 1.1312], normal: [-0.999941, 0.006419, 0.008730], size: 0.2}
  - {family: tag36h11, id: 8, position: [7.0077, 3.9083, 0.9015], normal: [-0.999838, -0.014342, 0.010837], size: 0.2}
  - {family: tag36h11, id: 9, position: [3.7703, 5.0052, 1.0278], normal: [0.024790, -0.999135, -0.033381], size: 0.2}
  - {family: tag36h11, id: 10, position: [8.0215, 0.5096, 1.0112], normal: [0.011163, 0.999923, -0.005389], size: 0.2}
  - {family: tag36h11, id: 11, position: [10.0141, 0.4887, 0.8021], normal: [-0.030852, 0.999524, 0.000755], size: 0.2}
  - {family: tag36h11, id: 12, position: [11.0039, 1.2088, 1.0928], normal: [-0.999920, 0.008887, -0.009040], size: 0.2}
  - {family: tag36h11, id: 13, position: [11.0069, 4.0032, 0.8997], normal: [-0.999871, -0.015104, -0.005537], size: 0.2}
  - {family: tag36h11, id: 14, position: [9.7931, 4.5064, 1.1960], normal: [-0.028286, -0.999476, -0.015711], size: 0.2}
  - {family: tag36h11, id: 15, position: [8.3198, 4.4916, 0.8001], normal: [-0.017191, -0.999574, -0.023577], size: 0.2}
  - {family: tag36h11, id: 16, position: [0.9875, 6.4996, 0.9210], normal: [0.018747, -0.999758, -0.011507], size: 0.2}
  - {family: tag36h11, id: 17, position: [3.5046, 6.4933, 1.0940], normal: [-0.000082, -0.999661, -0.026032], size: 0.2}
  - {family: tag36h11, id: 18, position: [5.9767, 6.4827, 0.8003], normal: [-0.002143, -0.999631, 0.027081], size: 0.2}
  - {family: tag36h11, id: 19, position: [-0.0161, 5.7434, 1.0008], normal: [0.999984, 0.003642, 0.004405], size: 0.2}
  - {family: tag36h11, id: 20, position: [7.0033, 5.7432, 0.9996], normal: [-0.999800, -0.013992, 0.014315], size: 0.2}
