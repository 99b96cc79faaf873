"""Stage 5: rollouts of plans through geometry and physics, costs, choice rules, variants."""
