format_version: 1
rooms: [{floor: [[0,0],[1,0],[0,1]], walls: {height: 2, material: m}, floor_material: m, ceiling_material: m}]
materials: {m: {diffuse: [0.5,0.5,0.5]}}
fiducials: [{family: tagStandard41h12, id: 5, position: [0.5,0,1], normal: [0,1,0], size: 0.1}]
