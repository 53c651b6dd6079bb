"""Benchmarks: each row measures one part of dock_sim against a ceiling, in the same run."""
