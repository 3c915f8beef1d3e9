# The mirror's nominal spec: the ideal paraboloid it is designed as, at 512 x 512 px, horizon
# radius half the image, centred. What a cart uses before its camera is calibrated; a real
# assembly is a few pixels off it (docs/camera-models.md, "Nominal and calibrated intrinsics"),
# so replace it by the camera-MODEL.yaml of `soi calibrate intrinsics` once a calibration run is in.
format_version: 1
model: paraboloid
width: 512
height: 512
parameters: {focal_radius: 256, cx: 255.5, cy: 255.5, max_field_angle_deg: 90}
