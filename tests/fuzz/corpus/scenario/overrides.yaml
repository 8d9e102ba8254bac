#set material.nu_p=0.1
#set loads.0.curve=[[0,0],[1,2]]
#set walls=[]
#set specimen.lattice.counts=[2, 2, 2]
#set output.directory=x
#set sets.new={all: true}
specimen:
  lattice: {type: face_centred_cubic, counts: [2, 2, 2], radius: 0.5}
material: {density: 1, kn: 1, deformable: false}
sets: {s: {box: {min: [0, 0, 0], max: [1, 1, 1]}}}
loads:
  - {set: s, curve: [[0, 1]]}
walls:
  - {point: [0, 0, 0], normal: [0, 1, 0], kn: 3}
time: {end: 1, dt: 1e-3}
