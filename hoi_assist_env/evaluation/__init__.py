"""Benchmarks that turn a predictor and a dataset into results (JSON, Markdown, figures)."""
