# The merge of the shards of k8s-sweep-job.yaml (docs/cluster.md), applied once that Job is
# complete (Kubernetes has no dependencies between Jobs):
#
#   kubectl wait --for=condition=complete --timeout=24h job/crane-sweep
#   kubectl apply -f tools/cluster/k8s-merge-job.yaml
#
# runs `crane sweep merge $SWEEP_OUT/shard-1 ... $SWEEP_OUT/shard-N --out $SWEEP_OUT/merged`,
# which refuses (exit 2, in the pod's log) a missing or doubled shard, shards of another file,
# ranges, method, seed, --runs or crane version, and a shard cut short. SWEEP_OUT and
# SWEEP_SHARDS must be the sweep Job's.
apiVersion: batch/v1
kind: Job
metadata:
  name: crane-sweep-merge
  labels:
    app.kubernetes.io/name: crane
    app.kubernetes.io/component: merge
spec:
  completions: 1
  # A refusal is no accident: retrying would refuse again.
  backoffLimit: 0
  template:
    metadata:
      labels:
        app.kubernetes.io/name: crane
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
          image: crane:0.1.0
          imagePullPolicy: IfNotPresent
          env:
            - name: SWEEP_SHARDS
              value: "8"
            - name: SWEEP_OUT
              value: /data/sweep-cluster
          command: ["/bin/sh", "-c"]
          args:
            - |
              set -eu
              set --
              k=1
              while [ "$k" -le "$SWEEP_SHARDS" ]; do
                set -- "$@" "$SWEEP_OUT/shard-$k"
                k=$((k + 1))
              done
              exec crane sweep merge "$@" --out "$SWEEP_OUT/merged"
          resources:
            requests:
              cpu: "1"
              memory: 256Mi
            limits:
              memory: 2Gi
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: crane-sweeps
