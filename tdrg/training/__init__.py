"""Training: one loop (`loop.fit`) driving a learner: offline full batch (one net, or K stacked
trials) or online DQN with replay and no target network."""
