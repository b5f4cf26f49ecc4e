# magbrush server on Kubernetes: the HTTP API with the SQLite queue and the results on one
# PersistentVolumeClaim, and a Service the workers (workers.yaml) reach it by.
#   kubectl create secret generic magbrush-token --from-literal=token="$(openssl rand -hex 32)"
#   kubectl apply -f deploy/k8s/server.yaml
# The image is deploy/Containerfile's (push it where the cluster pulls from and change
# "image:"). docs/deploy.md ("Kubernetes") has the rest; scripts/test lints this file.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: magbrush-state
  labels:
    app.kubernetes.io/name: magbrush
spec:
  # One node mounts it: SQLite (WAL) needs a local, single-writer file system, never NFS.
  accessModes: ["ReadWriteOnce"]
  resources:
    requests:
      storage: 50Gi
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: magbrush-server
  labels:
    app.kubernetes.io/name: magbrush
    app.kubernetes.io/component: server
spec:
  # Exactly one server: the queue is one SQLite database with one writer. Recreate (not a
  # rolling update) stops the old pod before the new one opens the database and the volume.
  replicas: 1
  strategy:
    type: Recreate
  selector:
    matchLabels:
      app.kubernetes.io/name: magbrush
      app.kubernetes.io/component: server
  template:
    metadata:
      labels:
        app.kubernetes.io/name: magbrush
        app.kubernetes.io/component: server
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      # The server ends its leases' bookkeeping on SIGTERM.
      terminationGracePeriodSeconds: 30
      containers:
        - name: server
          image: magbrush:0.1
          imagePullPolicy: IfNotPresent
          args:
            - serve
            - --host
            - 0.0.0.0
            - --port
            - "8080"
            - --db
            - /var/lib/magbrush/magbrush.db
            - --data
            - /var/lib/magbrush/data
            - --workers
            - "0"
          env:
            - name: MAGBRUSH_TOKEN
              valueFrom:
                secretKeyRef:
                  name: magbrush-token
                  key: token
          ports:
            - name: http
              containerPort: 8080
              protocol: TCP
          readinessProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 10
            timeoutSeconds: 3
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            initialDelaySeconds: 10
            periodSeconds: 20
            timeoutSeconds: 5
            failureThreshold: 3
          resources:
            requests:
              cpu: 500m
              memory: 512Mi
            limits:
              memory: 2Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: state
              mountPath: /var/lib/magbrush
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: state
          persistentVolumeClaim:
            claimName: magbrush-state
        - name: tmp
          emptyDir: {}
---
apiVersion: v1
kind: Service
metadata:
  name: magbrush-server
  labels:
    app.kubernetes.io/name: magbrush
spec:
  selector:
    app.kubernetes.io/name: magbrush
    app.kubernetes.io/component: server
  ports:
    - name: http
      port: 8080
      targetPort: http
      protocol: TCP
