# expect: cannot open scenario file '{dir}/no_such_scenario.yaml': No such file or directory
# args: run {dir}/no_such_scenario.yaml
