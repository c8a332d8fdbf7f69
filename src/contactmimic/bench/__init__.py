"""Benchmarks: scripts that measure side by side with their baseline in one run and print JSON."""
