# Settings of the API and worker pods (UAV_PLANNER_*, docs/service.md "Settings").
apiVersion: v1
kind: ConfigMap
metadata:
  name: uav-mission-planner
  labels:
    app.kubernetes.io/name: uav-mission-planner
data:
  # two planner processes per pod, matching the pod's CPU limit (resources.limits.cpu)
  UAV_PLANNER_WORKERS: "2"
  UAV_PLANNER_QUEUE_LENGTH: "8"
  # the drain on SIGTERM is plan_time_budget_s + kill_grace_s + 5 s = 37 s, below the pods'
  # terminationGracePeriodSeconds (60): raise both together
  UAV_PLANNER_PLAN_TIME_BUDGET_S: "30"
  UAV_PLANNER_KILL_GRACE_S: "2"
  # 2 workers x 1024 MiB address space within the container's 2 GiB limit
  UAV_PLANNER_WORKER_MEMORY_MB: "1024"
  UAV_PLANNER_LOG_LEVEL: "info"
