format_version: 1
materials: &m {x: *m}
rooms: &a [*a]
