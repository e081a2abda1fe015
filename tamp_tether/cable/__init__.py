"""The cable: straight segments, their constraints, and judging a plan against them."""
