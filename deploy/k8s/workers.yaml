# magbrush workers on Kubernetes: an indexed Job of N pods (parallelism N), each a
# `magbrush worker` that claims jobs from the server's Service and uploads every result to it
# over HTTP (so the workers need no access to the server's volume).
#   kubectl apply -f deploy/k8s/workers.yaml      (after server.yaml and the Secret)
# Submit the sweep first: each pod takes job after job and exits 0 when the queue has been
# empty for --idle-exit-s, so the Job completes with the sweep. docs/deploy.md has the details.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: magbrush-work
  labels:
    app.kubernetes.io/name: magbrush
spec:
  # The workers' shared work directory: a job whose pod died resumes on another pod from the
  # checkpoint left here. Needs a ReadWriteMany storage class (NFS, CephFS, ...); without
  # one, replace it by an emptyDir and a re-leased job starts over.
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 20Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: magbrush-workers
  labels:
    app.kubernetes.io/name: magbrush
    app.kubernetes.io/component: worker
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  # A pod that fails (not a job that fails: that is reported to the server) is retried.
  backoffLimit: 8
  template:
    metadata:
      labels:
        app.kubernetes.io/name: magbrush
        app.kubernetes.io/component: worker
    spec:
      restartPolicy: OnFailure
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      # SIGTERM (eviction, preemption, scale-down): the worker runs on to its next checkpoint
      # for at most --stop-grace-s, gives the job back and exits; the grace period is longer.
      terminationGracePeriodSeconds: 60
      containers:
        - name: worker
          image: magbrush:0.1
          imagePullPolicy: IfNotPresent
          args:
            - worker
            - --name
            - k8s-w$(WORKER_INDEX)
            - --idle-exit-s
            - "120"
            - --stop-grace-s
            - "45"
            - --work-dir
            - /work
          env:
            - name: WORKER_INDEX
              valueFrom:
                fieldRef:
                  fieldPath: metadata.annotations['batch.kubernetes.io/job-completion-index']
            - name: MAGBRUSH_SERVER
              value: http://magbrush-server:8080
            - name: MAGBRUSH_TOKEN
              valueFrom:
                secretKeyRef:
                  name: magbrush-token
                  key: token
          resources:
            # One job runs the engine's threads on the cores it gets; 2 cores per worker.
            requests:
              cpu: "2"
              memory: 1Gi
            limits:
              memory: 4Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: work
              mountPath: /work
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: work
          persistentVolumeClaim:
            claimName: magbrush-work
        - name: tmp
          emptyDir: {}
