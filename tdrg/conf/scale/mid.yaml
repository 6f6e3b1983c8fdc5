# Between quick and paper: the cheapest setting at which the paper's budget-set numbers (TD's
# final loss, V_O and the regimes read from it) are comparable. Only offline Cart Pole has one
# (conf/preset/offline_cartpole_mid.yaml, docs/presets.md); other envs have no mid preset.
name: mid
