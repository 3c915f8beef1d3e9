# soi-cartd against soi-sim running the `office` scene (the hil tests and `scripts/demo` write
# their own copies with their temporary paths). Start the simulator first:
#   soi-sim --scene office --modbus-pty /tmp/soi/drive --control /tmp/soi/sim.sock
format_version: 1
name: sim-cart
scene: office                  # the built-in scene (share/soi/scenes), as soi-sim finds it
fiducials: {map: office-survey}   # the surveyed map (soi-sim survey office), not the scene's exact tags
data_dir: /tmp/soi/runs
clock: lockstep                     # stamps in simulator time: they compare directly with the truth
sim: {socket: /tmp/soi/sim.sock}
control_hz: 100
cart: {wheel_diameter_m: 0.165, track_width_m: 0.40, camera_offset_m: [0, 0, 1.6]}
drive:
  type: zlac8015d
  transport: rtu
  device: /tmp/soi/drive       # the simulator's pty symlink
  baud: 115200
  slave_id: 1
  watchdog_ms: 500
  response_timeout_ms: 250    # the simulator shares the CPU with everything else
gpio: {type: sim, socket: /tmp/soi/sim.sock}
camera: {type: sim, pixel_format: gray8, model: camera-paraboloid-nominal-512.yaml}  # nominal, until calibrated
gamepad: {type: sim, socket: /tmp/soi/sim.sock}
api: {socket: /tmp/soi/cartd.sock}
capture: {jpeg_quality: 90, encoder_threads: 1, disk_reserve_mb: 64, live: true}
preview: {enabled: true, hz: 5, width: 1024, height: 256, jpeg_quality: 70}  # docs/cartd.md
console: {bind: 127.0.0.1, port: 8080}  # the browser console (docs/console.md); token in data_dir
safety: {run_requires_console_link: false}
zigzag: {row_spacing_m: 0.25, speed_m_s: 0.18}
log: {level: info}
