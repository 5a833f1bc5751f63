# omniwarp serve on Kubernetes: a Deployment of stateless replicas sharing one calibration
# directory (a ReadWriteMany volume), behind a Service. Any replica can take any request: a
# camera PUT on one is read from the shared directory by all the others on their next request.
# Not applied on the machine this file was written on.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: omniwarp-cameras
spec:
  accessModes: ["ReadWriteMany"]   # NFS, CephFS, EFS, Filestore...: shared by every replica
  resources:
    requests:
      storage: 1Gi
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: omniwarp
  labels: { app: omniwarp }
spec:
  replicas: 3
  selector:
    matchLabels: { app: omniwarp }
  template:
    metadata:
      labels: { app: omniwarp }
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "8080"
        prometheus.io/path: /metrics
    spec:
      # Longer than the preStop pause + --drain-ms + --timeout-ms + --header-timeout-ms:
      # requests in flight finish on SIGTERM.
      terminationGracePeriodSeconds: 50
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        fsGroup: 10001
      containers:
        - name: omniwarp
          image: omniwarp:latest        # built from deploy/Dockerfile
          args:
            - --addr=0.0.0.0:8080
            - --calib-dir=/data/cameras
            - --backend=auto
            - --workers=2
            - --queue=16
            - --timeout-ms=30000
            - --max-body-bytes=33554432
            - --cache-bytes=536870912
            - --max-pixels=8000000
            - --max-output-pixels=8000000
            - --header-timeout-ms=10000
            - --max-connections=1024
            - --drain-ms=1000
          ports:
            - { name: http, containerPort: 8080 }
          readinessProbe:               # the backend is up and the pod is not draining
            httpGet: { path: /readyz, port: http }
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            httpGet: { path: /healthz, port: http }
            initialDelaySeconds: 5
            periodSeconds: 10
            failureThreshold: 3
          lifecycle:
            preStop:                    # let the Service drop the endpoint before SIGTERM
              exec: { command: ["sleep", "5"] }
          resources:
            # README's bound: cache-bytes + (workers + queue) x max-body-bytes
            #   + workers x (8 x max-pixels + 24 x max-output-pixels) + max-connections x 96 KiB
            #   + 16 MiB (PUT bodies)
            # = 512 MiB + 18 x 32 MiB + 2 x (64 MB + 192 MB) + 112 MiB, about 1.8 GB.
            requests: { cpu: "2", memory: 1Gi }
            limits: { memory: 2Gi }
          volumeMounts:
            - { name: cameras, mountPath: /data/cameras }
      volumes:
        - name: cameras
          persistentVolumeClaim:
            claimName: omniwarp-cameras
---
apiVersion: v1
kind: Service
metadata:
  name: omniwarp
spec:
  selector: { app: omniwarp }
  ports:
    - { name: http, port: 80, targetPort: http }
