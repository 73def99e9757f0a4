"""Design of optimally fault-tolerant robots."""
