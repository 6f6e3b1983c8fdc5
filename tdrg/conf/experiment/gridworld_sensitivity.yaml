# @package _global_
# The RG bad-share question (Fig. 4: 38 of 80 RG trials bad): RG's final bad share on Grid World
# under each setting the paper leaves open or the quick preset changes, one at a time
# (conf/sensitivity/). Not a paper experiment: `make gridworld-sensitivity` runs it.
defaults:
  - override /env: gridworld
  - override /method: rg
experiment:
  name: gridworld_sensitivity
  trials: {quick: 20, paper: 20}
  seed_base: 100
  trials_reason: "20 RG trials per setting: a 95 % Clopper-Pearson interval then excludes 80 % with 82 % power when the share is 48 %, and excludes 48 % with 80 % power when it is 80 %"
  note: "RG only, ${experiment.trials.quick} trials per setting on seeds ${experiment.seed_base}+, one change from the quick Grid World preset each"
# Seeds outermost: the sweep trains every setting at seed 100, then at 101, ..., so a sweep
# stopped early (or its report read mid-way) has the same trials in every setting.
hydra:
  sweeper:
    params:
      seed: range(${experiment.seed_base},${tdrg.add:${experiment.seed_base},${experiment.trials.${scale.name}}},${trials})
      +sensitivity: base,steps_paper,lr_high,lr_low,width_half,init_xavier,terminal_mask
