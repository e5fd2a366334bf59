"""Training a network on a data set: optimisers, metrics, the training run and the shipped recipes."""
