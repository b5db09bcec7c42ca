"""Bags to frequency responses, comparison with a model, diagnosis of the missing effect, reports."""
