# Plan-job workers without HTTP: python -m service worker (the image's ENTRYPOINT, tini,
# stays PID 1), taking jobs from the PostgreSQL job store the API writes to.
# It serves no port: its probes run `python -m service worker --probe live|ready`, which
# check the files its maintenance pass touches (live: the event loop runs; ready: it reached
# the job store), fresh within three passes plus 5 s (docs/service.md, "Deploying").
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
          startupProbe:
            exec:
              command: ["python", "-m", "service", "worker", "--probe", "live"]
            periodSeconds: 5
            timeoutSeconds: 5
            failureThreshold: 24
          livenessProbe:
            exec:
              command: ["python", "-m", "service", "worker", "--probe", "live"]
            periodSeconds: 20
            timeoutSeconds: 5
            failureThreshold: 3
          readinessProbe:
            exec:
              command: ["python", "-m", "service", "worker", "--probe", "ready"]
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 3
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
