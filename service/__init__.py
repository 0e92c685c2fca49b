"""uav-mission-planner HTTP service, schemas, worker pool and CLI."""
