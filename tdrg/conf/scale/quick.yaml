# Minutes on a laptop CPU; per-env changes in conf/preset/*_quick.yaml.
name: quick
