# An evdevs study as a Kubernetes Indexed Job (docs/STUDIES.md, "Kubernetes"; deploy/README.md
# for the image). Pod K of the Job (K = JOB_COMPLETION_INDEX = 0 … N-1) runs shard K+1/N into
# OUT_DIR/part-K.csv on the shared volume; deploy/k8s/merge-job.yaml then merges the parts into
# OUT_DIR/all.csv.
#
#   kubectl apply -f deploy/k8s/sweep-job.yaml
#   kubectl wait --for=condition=complete --timeout=24h job/evdevs-sweep
#   kubectl apply -f deploy/k8s/merge-job.yaml
#
# To change the number of shards, set `completions` and SHARDS together (and SHARDS in
# merge-job.yaml); `parallelism` is how many run at once. A mismatch is caught by the merge,
# which checks that every point of the study appears exactly once. Jobs cannot be changed once
# created: `kubectl delete job evdevs-sweep evdevs-merge` before applying another study (the
# volume and its folders stay). Give each study its own OUT_DIR: --resume continues whatever
# part files the folder already holds.
# The study: STUDY names a file in the image (the bundled studies are in
# /opt/evdevs/models/studies/), or your own, from the optional ConfigMap `evdevs-study`:
#   kubectl create configmap evdevs-study --from-file=study.ron=my_study.ron
# and STUDY=/study/study.ron; its `topology` is then an absolute path in the image
# (/opt/evdevs/models/bev_bolt.ron) or another key of the same ConfigMap ("model.ron").
---
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: evdevs-results
  labels:
    app.kubernetes.io/name: evdevs
spec:
  # ReadWriteMany: the pods of the Job may run on different nodes (NFS, CephFS, EFS, Filestore…).
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 1Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: evdevs-sweep
  labels:
    app.kubernetes.io/name: evdevs
    app.kubernetes.io/component: sweep
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  # Each index is retried on its own (a pod evicted or failed); the retry continues the part
  # (--resume). A new pod starts only once the old one has stopped, so no part has two writers.
  backoffLimitPerIndex: 3
  podReplacementPolicy: Failed
  template:
    metadata:
      labels:
        app.kubernetes.io/name: evdevs
        app.kubernetes.io/component: sweep
    spec:
      restartPolicy: Never
      securityContext:
        runAsNonRoot: true
        runAsUser: 1000
        runAsGroup: 1000
        fsGroup: 1000
      containers:
        - name: sweep
          image: registry.example.com/evdevs:0.1.0
          env:
            - name: STUDY
              value: /opt/evdevs/models/studies/bolt_mass_drag.ron
            - name: OUT_DIR # one folder of the volume per study: a new study, a new folder
              value: /results/bolt_mass_drag
            - name: SHARDS # = completions
              value: "4"
            - name: JOBS # threads per pod = the CPU request
              value: "2"
          command: ["/bin/sh", "-c"]
          args:
            - >-
              mkdir -p "$OUT_DIR" &&
              exec evdevs sweep "$STUDY"
              --out "$OUT_DIR/part-${JOB_COMPLETION_INDEX}.csv"
              --jobs "$JOBS"
              --shard "$((JOB_COMPLETION_INDEX + 1))/$SHARDS"
              --resume
          resources:
            requests:
              cpu: "2"
              memory: 256Mi
            limits:
              memory: 1Gi
          volumeMounts:
            - name: results
              mountPath: /results
            - name: study
              mountPath: /study
              readOnly: true
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: evdevs-results
        - name: study
          configMap:
            name: evdevs-study
            optional: true
