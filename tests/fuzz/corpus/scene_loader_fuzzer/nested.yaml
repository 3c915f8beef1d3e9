format_version: 1
rooms: [[[[[[x]]]]]]
