# Planning is CPU-bound: both Deployments scale on CPU (the metrics server must run).
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: uav-mission-planner-api
  labels:
    app.kubernetes.io/name: uav-mission-planner
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: uav-mission-planner-api
  minReplicas: 2
  maxReplicas: 10
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
  behavior:
    scaleDown:
      # a scale-down drains plans for up to 37 s: do not flap
      stabilizationWindowSeconds: 300
---
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: uav-mission-planner-worker
  labels:
    app.kubernetes.io/name: uav-mission-planner
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: uav-mission-planner-worker
  minReplicas: 2
  maxReplicas: 10
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
  behavior:
    scaleDown:
      stabilizationWindowSeconds: 300
