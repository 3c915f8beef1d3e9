# soi-cartd on a real cart: a ZLAC8015D dual hub-motor drive on a USB-RS485 adapter, a V4L2
# camera looking up into the paraboloidal mirror, e-stop, bumpers and lights on a gpiochip.
# Install as /etc/soi/cart.yaml and run `soi-cartd --config /etc/soi/cart.yaml` (or the systemd
# unit soi-cartd.service). docs/cartd.md lists every field.
format_version: 1
name: cart-1
scene: office                       # the building's floor plan (scene format):
                                    # a file (relative to this one), or a built-in scene's name
fiducials: {map: office-survey}     # the building's surveyed fiducial map (docs/fiducial-map.md):
                                    # a file (relative to this one), or a built-in map's name
data_dir: /var/lib/soi/runs         # one folder per run
clock: steady
control_hz: 100
cart: {wheel_diameter_m: 0.165, track_width_m: 0.40, camera_offset_m: [0, 0, 1.6]}
drive:
  type: zlac8015d                   # docs/modbus-drive.md
  transport: rtu
  device: /dev/ttyUSB0              # the USB-RS485 adapter
  baud: 115200
  slave_id: 1
  watchdog_ms: 300                  # the drive stops both wheels if the daemon goes silent
gpio:
  type: gpiod                       # libgpiod; `gpioinfo` lists the chip's lines
  chip: gpiochip0
  debounce_ms: 10
  estop: {line: 17, active_low: true}
  bumper_front: {line: 27, active_low: true}
  bumper_rear: {line: 22, active_low: true}
  status_led: {line: 5}
  beeper: {line: 6}
  fiducial_lights: {line: 13}
camera:
  type: v4l2                        # `v4l2-ctl --list-formats-ext -d /dev/video0`
  device: /dev/video0
  width: 1024
  height: 1024
  pixel_format: mjpeg
  fps: 15
  # The intrinsics: a UVC camera states none of its own. These are the mirror's nominal values
  # for a 1024 x 1024 image circle; replace them with the calibration of this cart's camera
  # (`soi calibrate intrinsics`, docs/calibration.md and docs/camera-models.md).
  model:
    model: paraboloid
    width: 1024
    height: 1024
    parameters: {focal_radius: 512, cx: 511.5, cy: 511.5}
api: {socket: /run/soi-cartd/api.sock}
capture: {jpeg_quality: 90, encoder_threads: 2, disk_reserve_mb: 512}
preview: {hz: 5, width: 1024, height: 256, jpeg_quality: 70}
console: {bind: 0.0.0.0, port: 8080}  # the operator console; login URL with its token in the log
safety: {deadman_timeout_s: 0.5, low_battery_v: 22.0}
tracking: {patch_size: 64, full_frame_every: 30}
zigzag: {row_spacing_m: 0.03, speed_m_s: 0.18}
log: {level: info}
