# A sharded sweep as a Kubernetes Indexed Job (docs/cluster.md): pod i of `completions` runs shard
# K = i + 1 of N,
#
#   crane sweep $SWEEP_FILE --runs $SWEEP_RUNS --seed $SWEEP_SEED --shard K/N --out $SWEEP_OUT/shard-K
#
# into the claim of k8s-pvc.yaml, mounted at /data. Then k8s-merge-job.yaml merges the shards.
# N is written twice, `completions` and SWEEP_SHARDS: change both (tools/cluster/check.sh checks
# that they agree, and with the merge Job's). A failed pod is retried on its own index
# (backoffLimitPerIndex, Kubernetes >= 1.29); a shard's outputs replace its earlier ones whole.
apiVersion: batch/v1
kind: Job
metadata:
  name: crane-sweep
  labels:
    app.kubernetes.io/name: crane
    app.kubernetes.io/component: sweep
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 4
  backoffLimitPerIndex: 2
  # One index failed for good: the merge would refuse the set, so stop the others.
  maxFailedIndexes: 0
  template:
    metadata:
      labels:
        app.kubernetes.io/name: crane
        app.kubernetes.io/component: sweep
    spec:
      restartPolicy: Never
      securityContext:
        runAsNonRoot: true
        runAsUser: 1000
        runAsGroup: 1000
        fsGroup: 1000
      containers:
        - name: shard
          # tools/cluster/Dockerfile, pushed where the cluster pulls from.
          image: crane:0.1.0
          imagePullPolicy: IfNotPresent
          env:
            - name: SWEEP_FILE
              value: /opt/crane/experiments/sweep.toml
            - name: SWEEP_RUNS
              value: "10000"
            - name: SWEEP_SEED
              value: "0"
            # --method, empty for the file's own.
            - name: SWEEP_METHOD
              value: ""
            # N: equal to `completions` above.
            - name: SWEEP_SHARDS
              value: "8"
            - name: SWEEP_OUT
              value: /data/sweep-cluster
          command: ["/bin/sh", "-c"]
          args:
            - |
              set -eu
              k=$((JOB_COMPLETION_INDEX + 1))
              set --
              [ -z "$SWEEP_METHOD" ] || set -- --method "$SWEEP_METHOD"
              mkdir -p "$SWEEP_OUT"
              exec crane sweep "$SWEEP_FILE" --runs "$SWEEP_RUNS" --seed "$SWEEP_SEED" "$@" \
                --shard "$k/$SWEEP_SHARDS" --progress plain --out "$SWEEP_OUT/shard-$k"
          resources:
            # crane uses every core it is given (a sweep's runs are independent).
            requests:
              cpu: "2"
              memory: 256Mi
            limits:
              cpu: "2"
              memory: 1Gi
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: crane-sweeps
