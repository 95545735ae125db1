# A motus sweep as a Kubernetes Indexed Job: one pod per shard, all writing into one
# volume; motus reads the shard from JOB_COMPLETION_INDEX (set by Kubernetes) and
# JOB_COMPLETIONS (set below: keep it equal to spec.completions).
#
#   kubectl apply -f docs/k8s-batch-job.yaml
#   kubectl wait --for=condition=complete job/motus-batch --timeout=2h
#   kubectl run motus-merge --rm -i --restart=Never --image=IMAGE --overrides=... \
#       -- motus batch merge /batch/sweep.toml -o /batch/out
#
# A pod that fails is retried (backoffLimitPerIndex) and skips the cases its index
# already finished. IMAGE is any image with the motus binary (cargo install --path
# crates/motus-cli) and the sweep's task files under /batch.
apiVersion: batch/v1
kind: Job
metadata:
  name: motus-batch
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimitPerIndex: 3
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: motus
          image: IMAGE
          command: ["motus", "batch", "/batch/sweep.toml", "--output", "/batch/out", "--quiet"]
          env:
            - name: JOB_COMPLETIONS
              value: "8"
            - name: MOTUS_ANSUR2_DIR
              value: /data/ansur2
          resources:
            requests:
              cpu: "4"
              memory: 2Gi
          volumeMounts:
            - name: work
              mountPath: /batch
            - name: ansur2
              mountPath: /data/ansur2
              readOnly: true
      volumes:
        - name: work
          persistentVolumeClaim:
            claimName: motus-work
        - name: ansur2
          persistentVolumeClaim:
            claimName: ansur2
