specimen: {file: ../particle_csv/ids.csv}
material: {density: 1000, kn: 1e6}
time: {end: 1e-3}
monitor: {probe: {position: [0, 0, 0]}}
