format_version: 1
drive: {type: zlac8015d, transport: tcp, host: 127.0.0.1, port: 502}
gpio: {type: gpiod, chip: gpiochip0, estop: {line: 17}}
camera: {type: v4l2, device: /dev/video0}
