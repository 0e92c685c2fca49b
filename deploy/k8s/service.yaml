apiVersion: v1
kind: Service
metadata:
  name: uav-mission-planner
  labels:
    app.kubernetes.io/name: uav-mission-planner
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: uav-mission-planner
    app.kubernetes.io/component: api
  ports:
    - name: http
      port: 80
      targetPort: http
