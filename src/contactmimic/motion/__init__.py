"""Motion clips: the schema, importers, labels (robot-agnostic; sits below tasks/)."""
