# A pod that mounts the results volume so the merged table can be copied out:
#
#   kubectl apply -f deploy/k8s/fetch-pod.yaml
#   kubectl wait --for=condition=ready pod/evdevs-fetch
#   kubectl cp evdevs-fetch:/results/bolt_mass_drag/all.csv all.csv
#   kubectl delete pod evdevs-fetch
#
# It sleeps for an hour at most, then stops by itself.
---
apiVersion: v1
kind: Pod
metadata:
  name: evdevs-fetch
  labels:
    app.kubernetes.io/name: evdevs
    app.kubernetes.io/component: fetch
spec:
  restartPolicy: Never
  securityContext:
    runAsNonRoot: true
    runAsUser: 1000
    runAsGroup: 1000
    fsGroup: 1000
  containers:
    - name: fetch
      image: registry.example.com/evdevs:0.1.0
      command: ["sleep", "3600"]
      resources:
        requests:
          cpu: 100m
          memory: 32Mi
      volumeMounts:
        - name: results
          mountPath: /results
          readOnly: true
  volumes:
    - name: results
      persistentVolumeClaim:
        claimName: evdevs-results
