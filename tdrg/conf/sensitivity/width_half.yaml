# @package _global_
# Half the paper's width.
train:
  hidden: [256, 512, 512]
