# Not applied by the kustomization: create the real Secret from your database's URL, e.g.
#   kubectl create secret generic uav-mission-planner-db \
#       --from-literal=job-store-url='postgresql://planner:PASSWORD@HOST:5432/planner'
apiVersion: v1
kind: Secret
metadata:
  name: uav-mission-planner-db
  labels:
    app.kubernetes.io/name: uav-mission-planner
type: Opaque
stringData:
  job-store-url: postgresql://planner:CHANGE-ME@postgres.example.internal:5432/planner
