# Plan-job workers without HTTP: python -m service worker (the image's ENTRYPOINT, tini,
# stays PID 1), taking jobs from the PostgreSQL job store the API writes to.
# No probes: the process serves no port, and tini exits (the container restarts) when it
# exits; a hung-worker check needs a health signal from the worker itself (docs/service.md,
# "Deploying").
apiVersion: apps/v1
kind: Deployment
metadata:
  name: uav-mission-planner-worker
  labels:
    app.kubernetes.io/name: uav-mission-planner
    app.kubernetes.io/component: worker
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: uav-mission-planner
      app.kubernetes.io/component: worker
  template:
    metadata:
      labels:
        app.kubernetes.io/name: uav-mission-planner
        app.kubernetes.io/component: worker
    spec:
      # above the 37 s drain of a running plan, as for the API
      terminationGracePeriodSeconds: 60
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: worker
          image: uav-mission-planner:0.1.0
          imagePullPolicy: IfNotPresent
          args: ["python", "-m", "service", "worker"]
          envFrom:
            - configMapRef:
                name: uav-mission-planner
          env:
            - name: UAV_PLANNER_JOB_STORE_URL
              valueFrom:
                secretKeyRef:
                  name: uav-mission-planner-db
                  key: job-store-url
          resources:
            requests:
              cpu: "1"
              memory: 1Gi
            limits:
              cpu: "2"
              memory: 2Gi
          securityContext:
            runAsNonRoot: true
            runAsUser: 10001
            runAsGroup: 10001
            readOnlyRootFilesystem: true
            allowPrivilegeEscalation: false
            capabilities:
              drop: ["ALL"]
            seccompProfile:
              type: RuntimeDefault
          volumeMounts:
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: tmp
          emptyDir:
            medium: Memory
            sizeLimit: 64Mi
