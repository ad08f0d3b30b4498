"""Leaf grounding: the exact shortcut, learned rule libraries and the rule grounder."""
