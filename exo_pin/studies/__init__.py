"""Studies built on the controllers: the comparison, robustness, ANOVA, the benchmark and the demo."""
