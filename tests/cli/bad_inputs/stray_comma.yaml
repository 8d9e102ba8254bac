# expect: stray_comma.yaml:2: YAML syntax error: unexpected ','
, specimen: {lattice: {counts: [1, 1, 1], radius: 1}}
