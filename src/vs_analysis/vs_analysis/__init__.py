"""Bags to frequency responses, model comparison, diagnosis of the missing effect."""
