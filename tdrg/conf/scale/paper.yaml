# The paper's hyper-parameters (meant for a GPU).
name: paper
