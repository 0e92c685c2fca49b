# Voluntary disruptions (node drains) keep one API pod serving.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: uav-mission-planner-api
  labels:
    app.kubernetes.io/name: uav-mission-planner
spec:
  minAvailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: uav-mission-planner
      app.kubernetes.io/component: api
