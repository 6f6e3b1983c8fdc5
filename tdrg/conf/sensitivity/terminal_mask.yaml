# @package _global_
# No bootstrap at terminal next states (the paper bootstraps there: method.terminal=bootstrap).
method:
  terminal: mask
