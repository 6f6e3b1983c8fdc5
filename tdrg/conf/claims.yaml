# The paper's quantitative claims, as data: `make report` turns each into a verdict per group of
# runs whose config is the claim's experiment (reproduced / contradicted / inconclusive / not
# run). Nothing else in tdrg may hard-code a paper number. Loaded and checked by
# tdrg/report/claims.py; the rules are stated in docs/report.md.
#
# Every claim: id, experiment (the preset whose config the runs must have), figure, kind, and
# what the kind needs. A claim of the paper (figure F1-F11) has `quote` (the paper's words,
# verbatim from td-vs-rg.tex, whitespace aside), `line` (its line there) and `reading` (how
# the claim tests it: the quote is never paraphrased); a claim beyond the paper (B1-B4) has
# `text` (its source and statement).
# - value: "about X": `metric` of `method` (where `condition`) is equivalent to `paper` within
#     `tol` (or `log_tol` decades with `scale: log10`); the tolerance's reason beside it.
# - paired: `metric` of `a` vs `b` on runs sharing seed and init fingerprint, `direction`
#     greater | less | greater_equal (non-inferiority, with `margin`); `scale: log10` optional.
#     The median difference, by the exact sign test. Every greater / less claim declares
#     `sesoi: {value, reason}`, its smallest effect of interest (in the metric's units): it is
#     contradicted when the median is significantly below it; a non-inferiority margin is its
#     own SESOI.
# - joint: per pair (same seed and init), every one of `events` ({metric, direction, scale}: a's
#     metric greater / less than b's) at once; the count of pairs showing all of them against
#     `sesoi.value`, the smallest share of pairs of interest (exact binomial).
# - association: within a group, every run: Spearman's rho of `metric` and `outcome`,
#     `direction` greater (rho > 0) | less; permutation test.
# - per_alpha: per pair, `a`'s reward under noise above `b`'s at 80 % or more of the alphas > 0;
#     the pairs counted by `rule: all` (exceptions below 0.2) or `rule: typical` (most pairs).
# - mcnemar: `condition` holds more often under `a` than under `b` on the same inits;
#     `paper: {a: [k, n], b: [k, n]}` (used for --plan); `sesoi` on the difference of the
#     shares: contradicted when it is significantly below it.
# - rate: k of n runs of `method` meet `condition` against the paper's `paper: {k, n}`.
# - all: every run meets `condition` (the paper's k = n, or its "0 of n" stated positively).
# - typical: most runs show `condition` (exact binomial against 1/2): the paper's one example
#     (`paper: {k: 1, n: 1}`), or its count where k > n / 2 and the count supports "most" but
#     no rate band (a rate within ±0.15 that the paper's own n rules out at any of ours).
# - trend: `metric`'s late-minus-early change over training, `direction` (median, sign test;
#     `sesoi` optional).
# - conjunction: every claim `of` holds (same code version).
# `failed`: a diverged (FAILED) run is a run that does not meet the condition (fail, the
# default), one that does (meet: a diverged run learnt no good policy), or left out (exclude).
# Every claim is judged in every group (scale) it applies to; the scale is on the row. A claim
# has no budget flag: whether a group's scale is the paper's budget is the group's (its scale),
# and a scale tuned on a claim's quantity lists it under `calibrated:` below (its rows read
# "calibrated", never reproduced or contradicted: docs/report.md).
# `all`: the exception bound is the tightest of 0.2 / 0.1 / 0.05 the paper's own count rules out
# (stats.all_bound: 0.05 for its 80 of 80, 0.2 for 10 of 10 or one example).
# `select: {stage: second}` keeps continuation runs (tdrg.init_run set), `first` the others.
# `given:` (rate, all, typical) counts only the method's runs that meet it (diverged runs left
# out there); `condition` is then what each counted run must show.
# Every SESOI, tolerance, share and margin was fixed from the paper's words or the quantity's
# resolution (its reason beside it), never from a verdict it would give.
calibrated:
  mid:
    claims: [td_loss_cartpole, td_vo_cartpole]
    reason: "conf/preset/offline_cartpole_mid.yaml was chosen on seeds 0-9 by training until TD's final loss and V_O were the paper's kind of number (docs/presets.md): at mid these two rows restate the tuning"
claims:
  # --- the central thesis: a lower loss and a worse policy, from the same init ----------------
  - id: central_thesis_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    quote: "RG's loss is around $10^{-9}$ and RG learns a bad policy, TD's loss is around $10^{-5}$ and TD learns a good policy. This means lower loss does not indicate a better policy."
    line: 288
    reading: "per pair (same init), RG's final loss below TD's and RG's final reward below TD's at once, in more than a fifth of the pairs"
    kind: joint
    a: rg
    b: td
    events:
      - {metric: final_loss, direction: less, scale: log10}
      - {metric: final_reward, direction: less}
    sesoi:
      value: 0.2
      reason: "the paper's 38 of 80 RG bad policies against 0 of 80 TD put RG's policy worse in about 0.475 of pairs (95 % Clopper-Pearson [0.36, 0.59]), its example with the lower loss; a fifth of pairs is the report's exception bound (stats.EXCEPTION_BOUND): below it the thesis would rest on exceptions"
    paper: {k: 38, n: 80}  # pairs with RG worse (its 38 bad of 80, TD's 0), its loss lower in each (1e-9 vs 1e-5): for --plan
  - id: central_thesis_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    quote: "Same as the Grid World problem, RG learns a bad policy with a lower loss."
    line: 491
    reading: "per pair (same init), RG's final loss below TD's and RG's final reward below TD's at once, in most pairs"
    kind: joint
    a: rg
    b: td
    events:
      - {metric: final_loss, direction: less, scale: log10}
      - {metric: final_reward, direction: less}
    sesoi:
      value: 0.5
      reason: "the paper says RG always learns a bad policy on Cart Pole and has the lower loss (9 of 10 RG runs in the bad regime): the joint event should hold in most pairs, the typical rule's one half"
  - id: loss_not_policy_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    quote: "it is easy to notice that lower Bellman residual error does not indicate a better policy."
    line: 217
    reading: "over every run of the Grid World group (TD and RG), a lower log10 final loss ranks with a lower final reward: Spearman rho > 0; contradicted if rho < 0 (the loss indicates the policy, as in supervised learning)"
    kind: association
    metric: final_loss
    scale: log10
    outcome: final_reward
    direction: greater
  - id: loss_not_policy_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    quote: "Same as the Grid World problem, RG learns a bad policy with a lower loss."
    line: 491
    reading: "over every run of the Cart Pole group (TD and RG), a lower log10 final loss ranks with a lower final reward: Spearman rho > 0; contradicted if rho < 0"
    kind: association
    metric: final_loss
    scale: log10
    outcome: final_reward
    direction: greater
  - id: rg_lower_loss_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    quote: "RG's loss is around $10^{-9}$ and RG learns a bad policy, TD's loss is around $10^{-5}$"
    line: 288
    reading: "RG's log10 final loss below TD's, pair by pair (median difference < 0; SESOI a factor of 2)"
    kind: paired
    metric: final_loss
    scale: log10
    a: rg
    b: td
    direction: less
    sesoi:
      value: 0.301
      reason: "a factor of 2 (0.301 decades), the report's tolerance for a printed loss: a smaller gap is within what the report calls the same loss"
  - id: rg_lower_loss_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    quote: "Besides, RG also has a lower loss shown in Figure \\ref{fig:Cart Pole Learning Dynamics} (c)."
    line: 469
    reading: "RG's log10 final loss below TD's, pair by pair (median difference < 0; SESOI a factor of 2)"
    kind: paired
    metric: final_loss
    scale: log10
    a: rg
    b: td
    direction: less
    sesoi:
      value: 0.301
      reason: "a factor of 2 (0.301 decades), the report's tolerance for a printed loss: a smaller gap is within what the report calls the same loss"
  - id: rg_more_bad_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    quote: "we empirically find that the RG method is more likely to learn a policy in a bad regime."
    line: 64
    reading: "Grid World: RG misses the goal more often than TD on the same inits (exact McNemar); the paper's counts 38 of 80 RG, 0 of 80 TD (line 236)"
    kind: mcnemar
    a: rg
    b: td
    condition: "goal_reached == 0"
    failed: meet  # a diverged run learnt no good policy
    sesoi:
      value: 0.15
      reason: "the difference of the two bad shares, RG's minus TD's: 0.15 is the report's equivalence band for a rate (stats.RATE_BAND), within which it calls two shares the same"
    paper: {a: [38, 80], b: [0, 80]}
  - id: rg_more_bad_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    quote: "nine of ten times $V_{pT}$ and $V_T$ obtained by RG is larger than 7.6923."
    line: 469
    reading: "Cart Pole: RG has V_pT and V_T above r_s / (1 - gamma) = 7.69 (the paper's bad-regime reading) more often than TD on the same inits (exact McNemar)"
    kind: mcnemar
    a: rg
    b: td
    condition: "V_pT > threshold and V_T > threshold"  # the paper's reading of the bad regime, not docs/regimes.md's stricter rule
    failed: meet
    sesoi:
      value: 0.15
      reason: "the difference of the two bad shares, RG's minus TD's: 0.15 is the report's equivalence band for a rate (stats.RATE_BAND), within which it calls two shares the same"
    paper: {a: [9, 10], b: [0, 10]}
  - id: td_outperforms_all_four
    experiment: td_vs_rg_gridworld
    figure: F2
    quote: "We show their performance in four different environments, TD outperforms RG in all environments."
    line: 596
    reading: "td_more_reward_* reproduced in all four environments at one code version"
    kind: conjunction
    of: [td_more_reward_gridworld, td_more_reward_cartpole, td_more_reward_mountaincar, td_more_reward_acrobot]
  # --- Fig. 2: accumulated reward during training, four envs -------------------------------
  - id: td_more_reward_gridworld
    experiment: td_vs_rg_gridworld
    figure: F2
    quote: "the TD method clearly learns a better policy during training in all four environments."
    line: 130
    reading: "Grid World: TD's late-half reward above RG's, pair by pair (median difference > 0; SESOI 5 % of the return range)"
    kind: paired
    metric: reward_late
    a: td
    b: rg
    direction: greater
    sesoi:
      value: 0.15
      reason: "5 % of the env's return range [-1.99, 1] (aggregate.return_range, docs/report.md A1): a 'clearly' better policy scores more than a twentieth of what a policy can score"
  - id: td_more_reward_cartpole
    experiment: td_vs_rg_cartpole
    figure: F2
    quote: "the TD method clearly learns a better policy during training in all four environments."
    line: 130
    reading: "Cart Pole: TD's late-half reward above RG's, pair by pair (median difference > 0; SESOI 5 % of the return range)"
    kind: paired
    metric: reward_late
    a: td
    b: rg
    direction: greater
    sesoi:
      value: 25
      reason: "5 % of the env's return range [-5, 500] (aggregate.return_range, docs/report.md A1): a 'clearly' better policy scores more than a twentieth of what a policy can score"
  - id: td_more_reward_mountaincar
    experiment: td_vs_rg_mountaincar
    figure: F2
    quote: "the TD method clearly learns a better policy during training in all four environments."
    line: 130
    reading: "Mountain Car: TD's late-half reward above RG's, pair by pair (median difference > 0; SESOI 5 % of the return range)"
    kind: paired
    metric: reward_late
    a: td
    b: rg
    direction: greater
    sesoi:
      value: 50
      reason: "5 % of the env's return range [-1000, 1] (aggregate.return_range, docs/report.md A1): a 'clearly' better policy scores more than a twentieth of what a policy can score"
  - id: td_more_reward_acrobot
    experiment: td_vs_rg_acrobot
    figure: F2
    quote: "the TD method clearly learns a better policy during training in all four environments."
    line: 130
    reading: "Acrobot: TD's late-half reward above RG's, pair by pair (median difference > 0; SESOI 5 % of the return range)"
    kind: paired
    metric: reward_late
    a: td
    b: rg
    direction: greater
    sesoi:
      value: 25
      reason: "5 % of the env's return range [-500, 0] (aggregate.return_range, docs/report.md A1): a 'clearly' better policy scores more than a twentieth of what a policy can score"
  - id: rg_reward_falls_gridworld
    experiment: td_vs_rg_gridworld
    figure: F2
    quote: "the accumulated reward of RG in Figure \\ref{fig:discrete state MDP accumulate reward comparsion} (a) decreases along with training"
    line: 130
    reading: "RG's Grid World reward: late-half mean below early-half mean, run by run (median change < 0)"
    kind: trend
    metric: reward
    method: rg
    direction: decreasing
    sesoi:
      value: 0.15
      reason: "5 % of Grid World's return range [-1.99, 1], as for its reward claims: a smaller fall would not show in Fig. 2 (a)"
  # --- Fig. 3: robustness, the reward under parameter noise at each alpha > 0 ----------------
  # The paper defines robustness as the decrement of the reward after perturbation, but what it
  # compares is the reward at each noise scale: "TD have higher accumulated rewards than RG at
  # almost all the noise scales ... that is, TD is more robust". A decrement R(0) - R(alpha) is
  # never compared (with RG at the reward floor TD's decrement is bound to be larger), and
  # alpha = 0 is no perturbation: each pair is compared at every alpha > 0 (stats.ALMOST).
  - id: td_more_robust_gridworld
    experiment: td_vs_rg_gridworld
    figure: F3
    quote: "At almost all $\\alpha$'s, models learned by TD have higher accumulated rewards, that is, TD is more robust."
    line: 199
    reading: "Grid World: in most pairs, TD's reward under noise above RG's at 80 % or more of the alphas > 0"
    kind: per_alpha
    a: td
    b: rg
    rule: typical
  - id: td_higher_under_noise_gridworld
    experiment: td_vs_rg_gridworld
    figure: F3
    quote: "all the policies obtained by TD have higher accumulated rewards than RG at almost all the noise scales."
    line: 172
    reading: "Grid World: in every pair (exceptions below 0.2), TD's reward under noise above RG's at 80 % or more of the alphas > 0"
    kind: per_alpha
    a: td
    b: rg
    rule: all
  - id: td_unchanged_by_small_noise_gridworld
    experiment: td_vs_rg_gridworld
    figure: F3
    quote: "Specifically, in (a), the model learned by TD almost does not change when the perturbation is small, which indicates that the TD method is much more robust in the Grid World environment."
    line: 172
    reading: "TD's Grid World reward without noise minus its mean reward at the small alphas (0 < alpha <= 1e-3, below a tenth of the initial weights' sd at the paper's width: quantities.SMALL_ALPHA): mean within ±0.15 of 0 (equivalence)"
    kind: value
    metric: robust_small_drop
    method: td
    paper: 0.0
    tol: 0.15  # 5 % of Grid World's return range [-1.99, 1], as for its reward claims
  - id: td_more_robust_cartpole
    experiment: td_vs_rg_cartpole
    figure: F3
    quote: "At almost all $\\alpha$'s, models learned by TD have higher accumulated rewards, that is, TD is more robust."
    line: 199
    reading: "Cart Pole: in most pairs, TD's reward under noise above RG's at 80 % or more of the alphas > 0"
    kind: per_alpha
    a: td
    b: rg
    rule: typical
  - id: td_higher_under_noise_cartpole
    experiment: td_vs_rg_cartpole
    figure: F3
    quote: "all the policies obtained by TD have higher accumulated rewards than RG at almost all the noise scales."
    line: 172
    reading: "Cart Pole: in every pair (exceptions below 0.2), TD's reward under noise above RG's at 80 % or more of the alphas > 0"
    kind: per_alpha
    a: td
    b: rg
    rule: all
  - id: td_more_robust_mountaincar
    experiment: td_vs_rg_mountaincar
    figure: F3
    quote: "At almost all $\\alpha$'s, models learned by TD have higher accumulated rewards, that is, TD is more robust."
    line: 199
    reading: "Mountain Car: in most pairs, TD's reward under noise above RG's at 80 % or more of the alphas > 0"
    kind: per_alpha
    a: td
    b: rg
    rule: typical
  - id: td_higher_under_noise_mountaincar
    experiment: td_vs_rg_mountaincar
    figure: F3
    quote: "all the policies obtained by TD have higher accumulated rewards than RG at almost all the noise scales."
    line: 172
    reading: "Mountain Car: in every pair (exceptions below 0.2), TD's reward under noise above RG's at 80 % or more of the alphas > 0"
    kind: per_alpha
    a: td
    b: rg
    rule: all
  - id: td_more_robust_acrobot
    experiment: td_vs_rg_acrobot
    figure: F3
    quote: "At almost all $\\alpha$'s, models learned by TD have higher accumulated rewards, that is, TD is more robust."
    line: 199
    reading: "Acrobot: in most pairs, TD's reward under noise above RG's at 80 % or more of the alphas > 0"
    kind: per_alpha
    a: td
    b: rg
    rule: typical
  - id: td_higher_under_noise_acrobot
    experiment: td_vs_rg_acrobot
    figure: F3
    quote: "all the policies obtained by TD have higher accumulated rewards than RG at almost all the noise scales."
    line: 172
    reading: "Acrobot: in every pair (exceptions below 0.2), TD's reward under noise above RG's at 80 % or more of the alphas > 0"
    kind: per_alpha
    a: td
    b: rg
    rule: all
  - id: td_more_robust_all_four
    experiment: td_vs_rg_gridworld
    figure: F3
    quote: "Then we introduce noise to parameters to show that models learned by TD are more robust."
    line: 596
    reading: "td_more_robust_* reproduced in all four environments at one code version"
    kind: conjunction
    of: [td_more_robust_gridworld, td_more_robust_cartpole, td_more_robust_mountaincar, td_more_robust_acrobot]
  # --- Fig. 4: Grid World from one init ----------------------------------------------------
  - id: rg_loss_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    quote: "the loss in Figure \\ref{fig:grid world learned policy} (e) is around $10^{-9}$"
    line: 217
    reading: "RG's final loss within one decade of 1e-9 (equivalence on log10)"
    kind: value
    metric: final_loss
    method: rg
    paper: 1.0e-9
    scale: log10
    log_tol: 1.0  # "around 1eX": within one decade
  - id: td_loss_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    quote: "the loss around $10^{-5}$ in (f)"
    line: 217
    reading: "TD's final loss within one decade of 1e-5 (equivalence on log10)"
    kind: value
    metric: final_loss
    method: td
    paper: 1.0e-5
    scale: log10
    log_tol: 1.0  # "around 1eX": within one decade
  - id: rg_values_at_threshold_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    quote: "For all  states except terminal states, the value is around $-0.2$ in the bad regime"
    line: 233
    reading: "every non-terminal state of every RG run with a bad policy (goal not reached) within ±0.02 of -0.2"
    kind: all
    method: rg
    given: "goal_reached == 0"  # the policy outcome, not the value regime (that is circular)
    condition: "V_nonterminal_min > -0.22 and V_nonterminal_max < -0.18"  # the regime rule's own margin, 0.1 |c| (docs/regimes.md), on every state
    paper: {k: 1, n: 1}  # the paper's one example (Fig. 4 c), stated of the bad regime
  - id: rg_goal_value_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    quote: "the goal state almost monotonically decreases with the training step and achieves -1.26, the lowest value among all state values."
    line: 235
    reading: "RG runs with a bad policy: the goal's final value within ±0.13 (10 %) of (c - r_T) / gamma = -1.263 (mean, equivalence)"
    kind: value
    metric: V_goal
    method: rg
    condition: "goal_reached == 0"
    paper: -1.263
    tol: 0.13  # 10 % of the value, the regime rule's relative margin
  - id: rg_bad_count_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    quote: "38 out of 80 times the RG method learns a bad policy"
    line: 236
    reading: "the share of RG runs that miss the goal within ±0.15 of 38/80 (Newcombe interval)"
    kind: rate
    method: rg
    condition: "goal_reached == 0"
    failed: meet  # a diverged run learnt no good policy
    paper: {k: 38, n: 80}
  - id: td_bad_count_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    quote: "TD learns all good policies."
    line: 236
    reading: "every TD run reaches the goal: the exception rate's 95 % upper bound below 0.05, the tightest bound the paper's own 0 misses in 80 rules out (stats.all_bound)"
    kind: all
    method: td
    condition: "goal_reached == 1"
    paper: {k: 80, n: 80}
  - id: td_values_above_threshold_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    quote: "However, for the TD case in (d), all the non-terminal state values are greatly larger than $-0.2$, which indicates this value function is in a good policy regime."
    line: 233
    reading: "most TD runs have every non-terminal state above -0.18, the bad regime's -0.2 plus the regime rule's margin 0.1 |c| (docs/regimes.md)"
    kind: typical
    method: td
    condition: "V_nonterminal_min > -0.18"
    paper: {k: 1, n: 1}  # the paper's one example (Fig. 4 d)
  - id: rg_goal_falls_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    quote: "For the RG method, as shown in Figure \\ref{fig:grid world learned policy} (g), the goal state almost monotonically decreases with the training step"
    line: 235
    reading: "RG runs with a bad policy: the goal's value over the late half of training below its early-half mean, run by run (median change < 0; SESOI 0.1)"
    kind: trend
    metric: V_goal_trend
    method: rg
    condition: "goal_reached == 0"
    direction: decreasing
    sesoi:
      value: 0.1
      reason: "the paper's goal value falls from its initial value (about 0) to -1.26; a fall of less than 0.1, under a tenth of that, would not read as 'decreases' in Fig. 4 (g)"
  - id: rg_goal_lowest_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    quote: "the goal state almost monotonically decreases with the training step and achieves -1.26, the lowest value among all state values."
    line: 235
    reading: "most RG runs with a bad policy end with the goal the lowest-valued state"
    kind: typical
    method: rg
    given: "goal_reached == 0"
    condition: "goal_lowest == 1"
    paper: {k: 1, n: 1}  # the paper's one example (Fig. 4 g)
  - id: td_values_rise_early_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    quote: "On the contrary, for the TD method, as shown in Figure \\ref{fig:grid world learned policy} (h), all state value functions increase with the training step initially."
    line: 235
    reading: "most TD runs: every state's value at the first logged point past a tenth of training above its first logged value"
    kind: typical
    method: td
    condition: "V_all_rise_early == 1"
    paper: {k: 1, n: 1}  # the paper's one example (Fig. 4 h)
  - id: td_small_loss_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    quote: "Both TD and RG can achieve small losses, however, we empirically find that the RG method is more likely to learn a policy in a bad regime."
    line: 64
    reading: "the thesis's precondition, TD's half: every TD run's final loss below 1e-4, one decade above the paper's TD loss of about 1e-5 (the report's 'around' tolerance)"
    kind: all
    method: td
    condition: "final_loss < 1e-4"
    failed: fail  # a diverged run reached no small loss
    paper: {k: 1, n: 1}  # stated in general: the exception bound 0.2
  - id: rg_small_loss_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    quote: "Both TD and RG can achieve small losses, however, we empirically find that the RG method is more likely to learn a policy in a bad regime."
    line: 64
    reading: "the thesis's precondition, RG's half: every RG run's final loss below 1e-4, as for TD"
    kind: all
    method: rg
    condition: "final_loss < 1e-4"
    failed: fail
    paper: {k: 1, n: 1}
  - id: thesis_precondition_gridworld
    experiment: td_vs_rg_gridworld
    figure: F4
    quote: "Both TD and RG can achieve small losses"
    line: 64
    reading: "td_small_loss_gridworld and rg_small_loss_gridworld both reproduced at one code version"
    kind: conjunction
    of: [td_small_loss_gridworld, rg_small_loss_gridworld]
  - id: bsg_dominates_terminals_gridworld
    experiment: td_vs_rg_gridworld
    figure: F11
    quote: "Moreover, TD does not use the gradient at the terminal state to update the parameter, therefore, the backward-semi gradient dominates the value change in terminal states."
    line: 565
    reading: "most RG runs: of the first-order change RG's full-batch gradient makes to the goal's and the traps' values, the backward-semi part's share |c_bsg| / (|c_semi| + |c_bsg|), averaged over the four cells and over the evaluation points, is above one half (terminal_share.py)"
    kind: typical
    method: rg
    condition: "terminal_bsg_share_mean > 0.5"
    paper: {k: 1, n: 1}  # stated in general, from the gradients' form, not counted
  # --- Fig. 5: gamma 0.85 ------------------------------------------------------------------
  - id: rg_at_threshold_gamma085
    experiment: gridworld_gamma085
    figure: F5
    quote: "In (c), all the states other than the terminal state reach a value around $r_t / (1-\\gamma)=-0.066$, which is a bad policy regime."
    line: 344
    reading: "every non-terminal state of every RG run with a bad policy within ±0.0067 of -0.0667"
    kind: all
    method: rg
    given: "goal_reached == 0"
    condition: "V_nonterminal_min > -0.0734 and V_nonterminal_max < -0.0600"  # the regime rule's margin, 0.1 |c|, on every state
    paper: {k: 1, n: 1}  # the paper's one example (Fig. 5 c)
  - id: td_above_threshold_gamma085
    experiment: gridworld_gamma085
    figure: F5
    quote: "In (h), all the states are larger than 0.066, which is a good policy regime."
    line: 344
    reading: "most TD runs have every non-terminal state above 0.066, as printed (positive; the regime's threshold is -0.066)"
    kind: typical
    method: td
    condition: "V_nonterminal_min > 0.066"  # as printed: "larger than 0.066"
    paper: {k: 1, n: 1}
  - id: rg_more_bad_gamma085
    experiment: gridworld_gamma085
    figure: F5
    quote: "The argument of policy regime holds for different $\\gamma$."
    line: 344
    reading: "Grid World at gamma 0.85, as at 0.9: RG misses the goal more often than TD on the same inits (exact McNemar); Fig. 5 shows RG's bad policy (a) beside TD's good one (f)"
    kind: mcnemar
    a: rg
    b: td
    condition: "goal_reached == 0"
    failed: meet  # a diverged run learnt no good policy
    sesoi:
      value: 0.15
      reason: "the difference of the two bad shares, RG's minus TD's: 0.15 is the report's equivalence band for a rate (stats.RATE_BAND), within which it calls two shares the same"
    paper: {a: [38, 80], b: [0, 80]}  # Fig. 4's counts (l. 236), the paper's only ones for this setting: for --plan
  - id: td_good_policy_gamma085
    experiment: gridworld_gamma085
    figure: F5
    quote: "In (h), all the states are larger than 0.066, which is a good policy regime."
    line: 344
    reading: "most TD runs at gamma 0.85 reach the goal (the good policy of Fig. 5 f)"
    kind: typical
    method: td
    condition: "goal_reached == 1"
    paper: {k: 1, n: 1}
  # --- Fig. 6: Grid World online, "similar to Figure 4" -----------------------------------
  - id: online_rg_lower_loss_gridworld
    experiment: gridworld_online
    figure: F6
    quote: "The result is similar to Figure \\ref{fig:grid world learned policy}."
    line: 398
    reading: "online Grid World, as Fig. 4: RG's log10 final loss below TD's, pair by pair (SESOI a factor of 2)"
    kind: paired
    metric: final_loss
    scale: log10
    a: rg
    b: td
    direction: less
    sesoi:
      value: 0.301
      reason: "a factor of 2 (0.301 decades), the report's tolerance for a printed loss: a smaller gap is within what the report calls the same loss"
  - id: online_rg_values_at_threshold_gridworld
    experiment: gridworld_online
    figure: F6
    quote: "The argument for a policy regime still holds."
    line: 398
    reading: "online Grid World, as Fig. 4: every non-terminal state of every RG run with a bad policy within ±0.02 of -0.2"
    kind: all
    method: rg
    given: "goal_reached == 0"
    condition: "V_nonterminal_min > -0.22 and V_nonterminal_max < -0.18"  # the regime rule's margin, 0.1 |c|, on every state
    paper: {k: 1, n: 1}  # "similar to Figure 4": its one example
  - id: online_td_good_policy_gridworld
    experiment: gridworld_online
    figure: F6
    quote: "The result is similar to Figure \\ref{fig:grid world learned policy}."
    line: 398
    reading: "online Grid World, as Fig. 4: most TD runs reach the goal"
    kind: typical
    method: td
    condition: "goal_reached == 1"
    paper: {k: 1, n: 1}
  - id: online_rg_more_bad_gridworld
    experiment: gridworld_online
    figure: F6
    quote: "The result is similar to Figure \\ref{fig:grid world learned policy}."
    line: 398
    reading: "online Grid World, as Fig. 4: RG misses the goal more often than TD on the same inits (exact McNemar)"
    kind: mcnemar
    a: rg
    b: td
    condition: "goal_reached == 0"
    failed: meet  # a diverged run learnt no good policy
    sesoi:
      value: 0.15
      reason: "the difference of the two bad shares, RG's minus TD's: 0.15 is the report's equivalence band for a rate (stats.RATE_BAND), within which it calls two shares the same"
    paper: {a: [38, 80], b: [0, 80]}  # "similar to Figure 4": its counts (l. 236), for --plan
  # --- Fig. 7: RG -> TD ----------------------------------------------------------------------
  - id: rg_then_td_leaves_bad_regime
    experiment: rg_then_td
    figure: F7
    quote: "The TD method jumps out of the bad policy regime learned by the RG method and enters the good policy regime"
    line: 402
    reading: "TD continued from an RG run that missed the goal: most such runs end outside the bad regime"
    kind: typical
    method: td
    select: {stage: second}
    given: "parent_goal_reached == 0"  # continued from an RG run with a bad policy
    condition: "regime_bad == 0"
    paper: {k: 1, n: 1}
  - id: rg_then_td_reaches_goal
    experiment: rg_then_td
    figure: F7
    quote: "TD learns a good policy and state values satisfy the monotonicity in general."
    line: 402
    reading: "TD continued from an RG run that missed the goal: most such runs reach the goal"
    kind: typical
    method: td
    select: {stage: second}
    given: "parent_goal_reached == 0"  # continued from an RG run with a bad policy
    condition: "goal_reached == 1"
    paper: {k: 1, n: 1}
  - id: rg_then_td_values_monotone
    experiment: rg_then_td
    figure: F7
    quote: "TD learns a good policy and state values satisfy the monotonicity in general."
    line: 402
    reading: "TD continued from an RG run that missed the goal: in most such runs, more than half of the non-terminal cells have a path of rising values to the goal's pre-terminal cell (the paper's monotonicity, l. 220)"
    kind: typical
    method: td
    select: {stage: second}
    given: "parent_goal_reached == 0"  # continued from an RG run with a bad policy
    condition: "V_monotone_share > 0.5"  # "in general": most states, as "most state values" reads more than half (probe_terminal_cartpole)
    paper: {k: 1, n: 1}
  - id: rg_then_td_loss_spike
    experiment: rg_then_td
    figure: F7
    quote: "At the beginning of these two figures, the loss and state value increase dramatically"
    line: 402
    reading: "TD continued from an RG run that missed the goal: in most, the largest loss of the first 10 % of steps is over 10 times the higher of RG's and TD's final loss"
    kind: typical
    method: td
    select: {stage: second}
    given: "parent_goal_reached == 0"  # continued from an RG run with a bad policy
    # the early maximum over the higher of RG's final loss and TD's own final level: above
    # TD's settled level, so a TD run that merely sits above RG's 1e-9 does not pass
    condition: "loss_spike_ratio > 10"
    paper: {k: 1, n: 1}
  - id: rg_then_td_value_spike
    experiment: rg_then_td
    figure: F7
    quote: "At the beginning of these two figures, the loss and state value increase dramatically"
    line: 402
    reading: "TD continued from an RG run that missed the goal: in most, the mean non-terminal value's peak in the first 10 % of steps stands more than 0.2 above both its first and its last value (an impulse)"
    kind: typical
    method: td
    select: {stage: second}
    given: "parent_goal_reached == 0"  # continued from an RG run with a bad policy
    condition: "V_spike_early > 0.2"  # 0.2 = |r_s / (1 - gamma)|, the bad regime's whole value: "dramatically"
    paper: {k: 1, n: 1}
  # --- Fig. 8: Cart Pole regimes -------------------------------------------------------------
  - id: rg_above_threshold_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    quote: "nine of ten times $V_{pT}$ and $V_T$ obtained by RG is larger than 7.6923."
    line: 469
    reading: "most RG runs have V_pT and V_T above 7.69: what the paper's 9 of 10 supports (its one-sided 95 % lower bound is 0.61, above 1/2); the share within ±0.15 of 9/10 cannot be shown at any n, the paper's own 10 runs keep the Newcombe interval of the difference wider"
    kind: typical
    method: rg
    condition: "V_pT > threshold and V_T > threshold"
    paper: {k: 9, n: 10}
  - id: td_good_regime_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    quote: "Models learned by TD are in the good policy regime."
    line: 469
    reading: "every TD run in the good regime by the report's regime rule (docs/regimes.md; exceptions below 0.2)"
    kind: all
    method: td
    condition: "regime_bad == 0"
    paper: {k: 10, n: 10}
  - id: rg_bad_regime_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    quote: "we have shown that RG always learns a bad policy in the Cart Pole problem"
    line: 469
    reading: "every RG run in the bad regime by the report's regime rule (docs/regimes.md; exceptions below 0.2), as td_good_regime_cartpole reads TD's good one"
    kind: all
    method: rg
    condition: "regime_bad == 1"
    failed: meet  # a diverged run learnt no good policy
    paper: {k: 10, n: 10}
  - id: td_vpt_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    quote: "for all the models learned by TD shown in \\ref{fig:discrete state MDP accumulate reward comparsion} (b), $V_{pT}$ are around -30"
    line: 469
    reading: "every TD model's V_pT within ±5 of -30 (exceptions below 0.2)"
    kind: all
    method: td
    condition: "V_pT > -35 and V_pT < -25"  # "around -30" printed to the nearest ten; ±5 rounds to it
    paper: {k: 10, n: 10}
  - id: td_vt_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    quote: "$V_T$ are less than -30"
    line: 469
    reading: "every TD model's V_T below -30 (exceptions below 0.2)"
    kind: all
    method: td
    condition: "V_T < -30"
    paper: {k: 10, n: 10}
  - id: td_vo_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    quote: "and $V_{O}$ are around 7."
    line: 469
    reading: "every TD model's V_O within ±1 of 7 (exceptions below 0.2)"
    kind: all
    method: td
    condition: "V_O > 6 and V_O < 8"  # Fig. 10 calls 6 to 7 "around 6 and 7": one unit
    paper: {k: 10, n: 10}
  - id: td_loss_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    quote: "The mean loss for TD is $0.138$"
    line: 491
    reading: "TD's final loss: the runs' mean of log10 within a factor of 2 of 0.138 (equivalence)"
    kind: value
    metric: final_loss
    method: td
    paper: 0.138
    scale: log10
    log_tol: 0.301  # a printed mean: within a factor of 2 (log10 2 = 0.301)
  - id: rg_loss_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    quote: "and $0.017$ for RG."
    line: 491
    reading: "RG's final loss: the runs' mean of log10 within a factor of 2 of 0.017 (equivalence)"
    kind: value
    metric: final_loss
    method: rg
    paper: 0.017
    scale: log10
    log_tol: 0.301  # a printed mean: within a factor of 2
  - id: probe_terminal_cartpole
    experiment: td_vs_rg_cartpole
    figure: F8
    quote: "Although the remaining one has $V_{pT} < 7.6923$, we find that most state values are in a bad regime."
    line: 469
    reading: "RG runs with V_pT below 7.69: in most of them, more than half of the 100 random-play episodes (probe.episodes) have a terminal value above 7.69 (the paper's one example: 66 of 100)"
    kind: typical
    method: rg
    given: "V_pT < threshold"  # the paper's exception: the RG run(s) whose V_pT is below 7.69
    condition: "probe_terminal_above > 50"  # "most state values are in a bad regime": more than half of the 100 episodes
    paper: {k: 1, n: 1}  # the paper's one such run
  # --- Fig. 9: Cart Pole, gamma 0.8 ----------------------------------------------------------
  - id: rg_above_threshold_gamma08
    experiment: cartpole_gamma08
    figure: F9
    quote: "In (b), however, nine of ten $V_{pT}$ larger than 5"
    line: 523
    reading: "most RG runs have V_pT above 5: what the paper's 9 of 10 supports (one-sided 95 % lower bound 0.61); the share within ±0.15 of 9/10 cannot be shown at any n (the paper's own 10 runs)"
    kind: typical
    method: rg
    condition: "V_pT > threshold"
    paper: {k: 9, n: 10}
  - id: td_vo_gamma08
    experiment: cartpole_gamma08
    figure: F9
    quote: "In (c), $V_O$ is actually around 4, this happens because the loss is not small enough"
    line: 523
    reading: "TD's V_O (mean over runs) within ±1 of 4, what the paper observed at its budget (the regime's definition says 5)"
    kind: value
    metric: V_O
    method: td
    paper: 4.0
    tol: 1.0  # one unit, as "around 7" above
  - id: td_vpt_gamma08
    experiment: cartpole_gamma08
    figure: F9
    quote: "but $V_{pT}$ in (c) is small enough."
    line: 523
    reading: "every TD run's V_pT far below 5, i.e. below c - |c| = 0 (docs/regimes.md; exceptions below 0.2)"
    kind: all
    method: td
    condition: "regime_VpT_below == 1"  # V_pT < c - |c| = 0: "far smaller" (docs/regimes.md)
    paper: {k: 10, n: 10}
  - id: probe_pre_terminal_gamma08
    experiment: cartpole_gamma08
    figure: F9
    quote: "the last one smaller than 5 because some of the pre-terminal state value is pretty small but most of the value is larger than 5"
    line: 523
    reading: "RG runs with V_pT below 5: in most of them, more than half of the 100 random-play episodes (probe.episodes) have a pre-terminal value above 5"
    kind: typical
    method: rg
    given: "V_pT < threshold"  # the paper's exception: the RG run(s) whose V_pT is below 5
    condition: "probe_pre_terminal_above > 50"  # "most of the value is larger than 5": more than half of the episodes
    paper: {k: 1, n: 1}  # the paper's one such run
  # --- Fig. 10: Cart Pole online -------------------------------------------------------------
  - id: td_online_cartpole
    experiment: cartpole_online
    figure: F10
    quote: "$V_{pT}$ all smaller than $r_t/(1-\\gamma) \\approx 7.6923$, which is in good policy regime."
    line: 553
    reading: "every online TD run's V_pT below 7.69 (exceptions below 0.2)"
    kind: all
    method: td
    condition: "V_pT < threshold"
    paper: {k: 20, n: 20}
  - id: td_vo_online_cartpole
    experiment: cartpole_online
    figure: F10
    quote: "In (c), all the $V_O$ is around 6 and 7"
    line: 553
    reading: "every online TD run's V_O in (5.5, 7.5) (exceptions below 0.2)"
    kind: all
    method: td
    condition: "V_O > 5.5 and V_O < 7.5"  # "around 6 and 7": within half a unit of [6, 7]
    paper: {k: 20, n: 20}
  - id: rg_online_cartpole
    experiment: cartpole_online
    figure: F10
    quote: "In (b), there are three times $V_O$ around 7 and $V_{pT} < 7.6923$"
    line: 553
    reading: "most online RG runs are not in that good regime (V_pT below 7.69 with V_O in (6, 8)): what the paper's 3 of 20 supports (17 of 20 not; one-sided 95 % upper bound of 3/20 is 0.34); the share within ±0.15 of 3/20 needs about 210 runs"
    kind: typical
    method: rg
    condition: "not (V_pT < threshold and V_O > 6 and V_O < 8)"  # "around 7": one unit, as above
    paper: {k: 17, n: 20}  # the 20 - 3 runs without "V_O around 7 and V_pT < 7.6923"
  # --- Fig. 11: backward-semi gradient (one run shown) --------------------------------------
  - id: bsg_values_fall
    experiment: bsg_gridworld
    figure: F11
    quote: "(a) shows all the state values decreasing along with training."
    line: 590
    reading: "most BSG runs: every cell's late-half mean below its early-half mean"
    kind: typical
    method: bsg
    condition: "V_all_fall == 1"  # every cell's late-half mean below its early-half mean
    paper: {k: 1, n: 1}
  - id: bsg_loss_rises_late
    experiment: bsg_gridworld
    figure: F11
    quote: "(b) shows the training loss and it is increasing in the latter stage"
    line: 590
    reading: "most BSG runs: final loss above twice its minimum, the minimum before 80 % of the steps"
    kind: typical
    method: bsg
    condition: "loss_rises_late == 1"  # final loss > 2 x its minimum, the minimum before 80 %
    paper: {k: 1, n: 1}
  - id: bsg_traps_highest
    experiment: bsg_gridworld
    figure: F11
    quote: "the three penalty states, which have a negative reward, have the top three values among all the states"
    line: 590
    reading: "most BSG runs: the traps hold the top values"
    kind: typical
    method: bsg
    condition: "traps_highest == 1"
    paper: {k: 1, n: 1}
  - id: bsg_goal_lowest
    experiment: bsg_gridworld
    figure: F11
    quote: "the goal state, which has a positive reward, has the lowest value."
    line: 590
    reading: "most BSG runs: the goal holds the lowest value"
    kind: typical
    method: bsg
    condition: "goal_lowest == 1"
    paper: {k: 1, n: 1}
  # --- beyond the paper: the textbook counterpoints, judged by the same rules (docs/report.md)
  - id: baird_td_diverges
    experiment: baird
    figure: B1
    text: "Baird 1995; Sutton & Barto 2018 §11.2: on Baird's star, off-policy semi-gradient TD's weights grow without bound (the weights and the loss both grow)"
    kind: conjunction
    of: [baird_td_weights_grow, baird_td_loss_grows]
  - id: baird_td_weights_grow
    experiment: baird
    figure: B1
    text: "Sutton & Barto 2018 §11.2 (Fig. 11.2): with the classic linear features and the expected update, semi-gradient TD's weights grow without bound (here: to over 1000 times their initial norm within the run)"
    kind: all
    method: td
    condition: "weight_growth > 1000"
    failed: meet  # the guard stops a Baird run only on NaN/inf: its weights overflowed
    paper: {k: 1, n: 1}  # the textbook's one figure: every init diverges
  - id: baird_td_loss_grows
    experiment: baird
    figure: B1
    text: "Baird 1995: TD's Bellman residual on the star grows with its weights (log10 loss, late half minus early half, increasing)"
    kind: trend
    metric: loss
    method: td
    direction: increasing
  - id: baird_rg_converges
    experiment: baird
    figure: B1
    text: "Baird 1995: residual gradient converges on the star: its loss falls toward 0 and its weights stay bounded"
    kind: conjunction
    of: [baird_rg_loss_falls, baird_rg_weights_bounded]
  - id: baird_rg_loss_falls
    experiment: baird
    figure: B1
    text: "Baird 1995: residual gradient's Bellman residual on the star falls toward 0 (log10 loss, late half minus early half, decreasing)"
    kind: trend
    metric: loss
    method: rg
    direction: decreasing
  - id: baird_rg_weights_bounded
    experiment: baird
    figure: B1
    text: "Baird 1995: residual gradient's weights stay bounded on the star (final norm under twice the initial: gradient descent on RG's convex quadratic at a stable step never leaves the initial norm)"
    kind: all
    method: rg
    condition: "weight_growth < 2"
    paper: {k: 1, n: 1}  # Baird's one run
  # Gradient-TD and emphatic TD on the star (Sutton & Barto 2018 §11.7-11.8, Figures 11.5-11.6),
  # fixed before any run of their presets. The book runs one w0; these runs start from torch's
  # seeded init (16 inits: the all-or-none rule's fewest is 14), so each claim is the book's
  # statement for any initial weights. Thresholds: one decade, the report's order of magnitude.
  - id: baird_tdc_pbe_not_ve
    experiment: baird_gradient_td
    figure: B5
    text: "Sutton & Barto 2018 §11.7 (Fig. 11.5): on Baird's star expected TDC's √PBE falls to zero while its √VE stays away from it (the system converges, but extremely slowly, to an optimal solution)"
    kind: conjunction
    of: [baird_tdc_pbe_falls, baird_tdc_ve_stays]
  - id: baird_tdc_pbe_falls
    experiment: baird_gradient_td
    figure: B5
    text: "Sutton & Barto 2018 §11.7 (Fig. 11.5): 'as intended, the PBE falls to zero': expected TDC's √PBE ends at least a decade below its start over the book's 1000 sweeps"
    kind: all
    method: tdc
    condition: "pbe_fall < 0.1"
    paper: {k: 1, n: 1}  # the book's one (expected, deterministic) run
  - id: baird_tdc_ve_stays
    experiment: baird_gradient_td
    figure: B5
    text: "Sutton & Barto 2018 §11.7 (Fig. 11.5): 'after 1000 iterations we are still far from an optimal solution, as we can see from the VE': expected TDC's final √VE is at least a decade above its final √PBE"
    kind: all
    method: tdc
    condition: "ve_over_pbe > 10"
    paper: {k: 1, n: 1}
  - id: baird_gtd2_pbe_falls
    experiment: baird_gradient_td
    figure: B5
    text: "Sutton et al. 2009; Sutton & Barto 2018 §11.7: GTD2, like TDC, descends the PBE: expected GTD2's √PBE ends at least a decade below its start over the book's 1000 sweeps"
    kind: all
    method: gtd2
    condition: "pbe_fall < 0.1"
    paper: {k: 1, n: 1}
  - id: baird_etd_converges
    experiment: baird_emphatic
    figure: B5
    text: "Sutton & Barto 2018 §11.8 (Fig. 11.6): expected one-step emphatic TD converges to the optimal solution on Baird's star: its final √VE is at least a decade below its start over the book's 1000 sweeps"
    kind: all
    method: etd
    condition: "value_error_fall < 0.1"
    paper: {k: 1, n: 1}
  # A target network on the star (Zhang, Yao & Whiteson 2021), fixed before any run of its
  # presets from the period map's spectral radius at lr 0.1 (conf/experiment/baird_target.yaml).
  - id: baird_target_stabilises
    experiment: baird_target
    figure: B5
    text: "Zhang, Yao & Whiteson 2021: a frozen target network stabilises off-policy linear TD on Baird's star once its period C is long enough: at C = 10 the weights still grow without bound, at C = 100 the residual falls"
    kind: conjunction
    of: [baird_target_c10_diverges, baird_target_c100_converges]
  - id: baird_target_c10_diverges
    experiment: baird_target
    figure: B5
    text: "With a target refreshed every 10 steps, TD's weights on the star still grow without bound (over 1000 times their initial norm in 10000 steps: the period map's spectral radius is 1.028)"
    kind: all
    method: td
    condition: "weight_growth > 1000"
    failed: meet  # overflowed weights are the divergence the claim states
    paper: {k: 1, n: 1}
  - id: baird_target_c100_converges
    experiment: baird_target_c100
    figure: B5
    text: "With a target refreshed every 100 steps, TD on the star converges: its Bellman residual falls (log10 loss, late half minus early half, decreasing; the period map's spectral radius is 0.986)"
    kind: trend
    metric: loss
    method: td
    direction: decreasing
  - id: slip_rg_farther_p01
    experiment: gridworld_slip
    figure: B3
    text: "Sutton & Barto 2018 §11.5: in a stochastic MDP single-sample RG minimises E[δ²], not the Bellman error, and converges to the wrong values: at slip 0.1 RG's distance to V* (max over non-terminal cells) is larger than TD's, pair by pair"
    kind: paired
    metric: vstar_distance_mdp
    a: rg
    b: td
    direction: greater
    sesoi:
      value: 0.05
      reason: "5 % of the goal reward r_G = 1, the margin of the RG-DS claims beside it"
  - id: slip_rg_ds_near_td_p01
    experiment: gridworld_slip
    figure: B3
    text: "Baird 1995; Sutton & Barto 2018 §11.5: RG on the dataset's drawn model (every pair of draws, j = k included: the exact Bellman-error gradient of that model, not Baird's independent-pair estimator) stays near TD: at slip 0.1 its distance to V* stays near TD's (not more than 0.05 above it, pair by pair)"
    kind: paired
    metric: vstar_distance_mdp
    a: td
    b: rg_ds
    direction: greater_equal
    margin: 0.05  # 5 % of the goal reward r_G = 1
  - id: slip_td_policy_optimal_p01
    experiment: gridworld_slip
    figure: B3
    text: "Sutton & Barto 2018 §11.5: TD's greedy policy is optimal under slip 0.1 for the model it trained on: its success rate over 1000 stochastic episodes is within 0.05 of that of the optimal policy of the model the dataset draws (value iteration on its draws' shares; the true MDP's optimum, which 10 draws per pair may not reveal, is slip_success_gap)"
    kind: all
    method: td
    condition: "slip_success_model_gap < 0.05"  # two rates of 1000 episodes near 0.9 differ by ~0.013 sd: 0.05 is ~4 sd
    paper: {k: 1, n: 1}  # the textbook's statement
  - id: slip_rg_farther_p02
    experiment: gridworld_slip_p02
    figure: B3
    text: "Sutton & Barto 2018 §11.5: in a stochastic MDP single-sample RG minimises E[δ²], not the Bellman error, and converges to the wrong values: at slip 0.2 RG's distance to V* (max over non-terminal cells) is larger than TD's, pair by pair"
    kind: paired
    metric: vstar_distance_mdp
    a: rg
    b: td
    direction: greater
    sesoi:
      value: 0.05
      reason: "5 % of the goal reward r_G = 1, the margin of the RG-DS claims beside it"
  - id: slip_rg_ds_near_td_p02
    experiment: gridworld_slip_p02
    figure: B3
    text: "Baird 1995; Sutton & Barto 2018 §11.5: RG on the dataset's drawn model (every pair of draws, j = k included: the exact Bellman-error gradient of that model, not Baird's independent-pair estimator) stays near TD: at slip 0.2 its distance to V* stays near TD's (not more than 0.05 above it, pair by pair)"
    kind: paired
    metric: vstar_distance_mdp
    a: td
    b: rg_ds
    direction: greater_equal
    margin: 0.05  # 5 % of the goal reward r_G = 1
  - id: slip_td_policy_optimal_p02
    experiment: gridworld_slip_p02
    figure: B3
    text: "Sutton & Barto 2018 §11.5: TD's greedy policy is optimal under slip 0.2 for the model it trained on: its success rate over 1000 stochastic episodes is within 0.05 of that of the optimal policy of the model the dataset draws (value iteration on its draws' shares; the true MDP's optimum, which 10 draws per pair may not reveal, is slip_success_gap)"
    kind: all
    method: td
    condition: "slip_success_model_gap < 0.05"  # two rates of 1000 episodes near 0.9 differ by ~0.013 sd: 0.05 is ~4 sd
    paper: {k: 1, n: 1}  # the textbook's statement
  - id: slip_rg_farther_p03
    experiment: gridworld_slip_p03
    figure: B3
    text: "Sutton & Barto 2018 §11.5: in a stochastic MDP single-sample RG minimises E[δ²], not the Bellman error, and converges to the wrong values: at slip 0.3 RG's distance to V* (max over non-terminal cells) is larger than TD's, pair by pair"
    kind: paired
    metric: vstar_distance_mdp
    a: rg
    b: td
    direction: greater
    sesoi:
      value: 0.05
      reason: "5 % of the goal reward r_G = 1, the margin of the RG-DS claims beside it"
  - id: slip_rg_ds_near_td_p03
    experiment: gridworld_slip_p03
    figure: B3
    text: "Baird 1995; Sutton & Barto 2018 §11.5: RG on the dataset's drawn model (every pair of draws, j = k included: the exact Bellman-error gradient of that model, not Baird's independent-pair estimator) stays near TD: at slip 0.3 its distance to V* stays near TD's (not more than 0.05 above it, pair by pair)"
    kind: paired
    metric: vstar_distance_mdp
    a: td
    b: rg_ds
    direction: greater_equal
    margin: 0.05  # 5 % of the goal reward r_G = 1
  - id: slip_td_policy_optimal_p03
    experiment: gridworld_slip_p03
    figure: B3
    text: "Sutton & Barto 2018 §11.5: TD's greedy policy is optimal under slip 0.3 for the model it trained on: its success rate over 1000 stochastic episodes is within 0.05 of that of the optimal policy of the model the dataset draws (value iteration on its draws' shares; the true MDP's optimum, which 10 draws per pair may not reveal, is slip_success_gap)"
    kind: all
    method: td
    condition: "slip_success_model_gap < 0.05"  # two rates of 1000 episodes near 0.9 differ by ~0.013 sd: 0.05 is ~4 sd
    paper: {k: 1, n: 1}  # the textbook's statement
  - id: loss_not_value_error_gridworld
    experiment: td_vs_rg_gridworld
    figure: B4
    text: "Fujimoto et al. 2022 (Why Should I Trust You, Bellman?): the Bellman error is a poor proxy for the value error; the paper's thesis in the value domain. Over every run of the Grid World group (each method), a lower log10 final loss ranks with a larger max |V - V*|: Spearman rho < 0; contradicted if rho > 0 (the loss tells the value error, as in supervised learning)"
    kind: association
    metric: final_loss
    scale: log10
    outcome: vstar_distance_mdp
    direction: less
  - id: loss_not_value_error_slip_p01
    experiment: gridworld_slip
    figure: B4
    text: "Fujimoto et al. 2022 (Why Should I Trust You, Bellman?): the Bellman error is a poor proxy for the value error; the paper's thesis in the value domain. Over every run of the Grid World group at p = 0.1 (each method), a lower log10 final loss ranks with a larger max |V - V*|: Spearman rho < 0; contradicted if rho > 0 (the loss tells the value error, as in supervised learning)"
    kind: association
    metric: final_loss
    scale: log10
    outcome: vstar_distance_mdp
    direction: less
  - id: loss_not_value_error_slip_p02
    experiment: gridworld_slip_p02
    figure: B4
    text: "Fujimoto et al. 2022 (Why Should I Trust You, Bellman?): the Bellman error is a poor proxy for the value error; the paper's thesis in the value domain. Over every run of the Grid World group at p = 0.2 (each method), a lower log10 final loss ranks with a larger max |V - V*|: Spearman rho < 0; contradicted if rho > 0 (the loss tells the value error, as in supervised learning)"
    kind: association
    metric: final_loss
    scale: log10
    outcome: vstar_distance_mdp
    direction: less
  - id: loss_not_value_error_slip_p03
    experiment: gridworld_slip_p03
    figure: B4
    text: "Fujimoto et al. 2022 (Why Should I Trust You, Bellman?): the Bellman error is a poor proxy for the value error; the paper's thesis in the value domain. Over every run of the Grid World group at p = 0.3 (each method), a lower log10 final loss ranks with a larger max |V - V*|: Spearman rho < 0; contradicted if rho > 0 (the loss tells the value error, as in supervised learning)"
    kind: association
    metric: final_loss
    scale: log10
    outcome: vstar_distance_mdp
    direction: less
