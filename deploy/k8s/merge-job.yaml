# Merges the parts of deploy/k8s/sweep-job.yaml into OUT_DIR/all.csv on the same volume, once
# that Job is complete:
#
#   kubectl wait --for=condition=complete --timeout=24h job/evdevs-sweep
#   kubectl apply -f deploy/k8s/merge-job.yaml
#   kubectl wait --for=condition=complete job/evdevs-merge
#
# STUDY, OUT_DIR and SHARDS must be those of the sweep Job. The parts are named one by one
# (part-0.csv … part-(SHARDS-1).csv), so a missing part is an error naming it; with --study the
# merge checks that every point of the study appears exactly once.
---
apiVersion: batch/v1
kind: Job
metadata:
  name: evdevs-merge
  labels:
    app.kubernetes.io/name: evdevs
    app.kubernetes.io/component: merge
spec:
  backoffLimit: 2
  template:
    metadata:
      labels:
        app.kubernetes.io/name: evdevs
        app.kubernetes.io/component: merge
    spec:
      restartPolicy: Never
      securityContext:
        runAsNonRoot: true
        runAsUser: 1000
        runAsGroup: 1000
        fsGroup: 1000
      containers:
        - name: merge
          image: registry.example.com/evdevs:0.1.0
          env:
            - name: STUDY
              value: /opt/evdevs/models/studies/bolt_mass_drag.ron
            - name: OUT_DIR
              value: /results/bolt_mass_drag
            - name: SHARDS
              value: "4"
          command: ["/bin/sh", "-c"]
          args:
            - >-
              set --;
              i=0;
              while [ "$i" -lt "$SHARDS" ]; do set -- "$@" "$OUT_DIR/part-$i.csv"; i=$((i + 1)); done;
              exec evdevs sweep merge "$@" --out "$OUT_DIR/all.csv" --study "$STUDY"
          resources:
            requests:
              cpu: "1"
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
