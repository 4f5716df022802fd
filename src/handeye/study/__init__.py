"""Studies: experiments, the ablation, the paper end to end, transfer to the robot and the studies beyond
the paper (robust transfer, online learning, planners, differential testing)."""
