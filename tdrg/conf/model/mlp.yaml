# The paper's Q-network: a ReLU MLP, `train.hidden` wide.
name: mlp
