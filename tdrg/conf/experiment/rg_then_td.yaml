# @package _global_
# Fig. 7: RG -> TD: each RG-trained Grid World model continued with TD (paper: 30000 steps);
# it leaves the bad regime, with a loss spike at the start. Fresh Adam, restarted schedule.
defaults:
  - override /env: gridworld
  - override /method: rg
experiment:
  name: rg_then_td
  trials: {quick: 4, paper: 10}
  stage_steps: {quick: 10000, paper: 30000}
  note: "quick: RG 20000 steps then TD 10000 (paper: 30000 TD steps); trials: our choice"
then:
  method: td
  steps: ${experiment.stage_steps.${scale.name}}
hydra:
  sweeper:
    params:
      seed: range(0,${experiment.trials.${scale.name}},${trials})
