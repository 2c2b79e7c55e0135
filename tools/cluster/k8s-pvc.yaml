# The volume every shard of a sweep writes to and the merge reads (docs/cluster.md). Kept apart
# from the Jobs so that deleting a Job (kubectl delete -f k8s-sweep-job.yaml) keeps the results.
# ReadWriteMany: the shards' pods may run on different nodes at once. Set storageClassName to a
# class that provides it (NFS, CephFS, Amazon EFS, Filestore, Azure Files); 1,000,000 runs take
# about 0.5 GB of runs.csv per copy (each shard's slice and the merged one).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: crane-sweeps
  labels:
    app.kubernetes.io/name: crane
spec:
  accessModes: [ReadWriteMany]
  # storageClassName: nfs-client
  resources:
    requests:
      storage: 10Gi
