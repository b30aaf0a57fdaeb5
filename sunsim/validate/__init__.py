"""Accuracy prediction, trade studies and reports."""
