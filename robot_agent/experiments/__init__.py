"""The CID and planner halves of `btfleet experiment paper`: training curves, retraining copies, optimal baselines."""
