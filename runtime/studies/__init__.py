"""Studies built on the evaluation API: the paper's reproduction and the single- vs dual-arm comparison."""
