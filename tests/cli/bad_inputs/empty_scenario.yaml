# expect: empty_scenario.yaml:1: expected a map of scenario sections (specimen, material, time, ...), got nothing
# (a file with only comments is an empty document)
