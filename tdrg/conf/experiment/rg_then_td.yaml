# @package _global_
# Fig. 7: RG -> TD: each RG-trained Grid World model continued with TD (paper: 30000 steps);
# it leaves the bad regime, with a loss spike at the start. Fresh Adam, restarted schedule.
defaults:
  - override /env: gridworld
  - override /method: rg
experiment:
  name: rg_then_td
  trials: {quick: 5, paper: 10}
  trials_reason: "5: its claims are the paper's one example, 'typical' (5 of 5 decide)"
  stage_steps: {quick: 10000, paper: 30000}
  note: "quick: RG 20000 steps then TD 10000 (paper: 30000 TD steps); trials: our choice (${experiment.trials.quick} at quick)"
then:
  method: td
  steps: ${experiment.stage_steps.${scale.name}}
hydra:
  sweeper:
    params:
      seed: range(${experiment.seed_base},${tdrg.add:${experiment.seed_base},${experiment.trials.${scale.name}}},${trials})
