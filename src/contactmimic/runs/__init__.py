"""A task id's runs: train and resume (``train``), evaluate a checkpoint (``evaluate``), export a
policy to ONNX (``export``). This layer sits above the registry, as mjlab's scripts sit above its
task registry: ``rl/`` below it knows models, PPO and checkpoints but no task id."""
