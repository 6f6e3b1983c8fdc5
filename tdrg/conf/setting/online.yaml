# Online: on-policy DQN, experience replay, epsilon-greedy behaviour, NO target network
# (RG is undefined with one). Per-env sizes in conf/preset/online_*.yaml.
name: online
epsilon: 0.2
env_steps_per_update: 1
warmup: 100
