# A Kubernetes Indexed Job: one pod per shard of one sweep. Adapt the image (one with this
# repository built: `cargo build --release`), the volume and the grid, then:
#   kubectl apply -f scripts/cluster/sweep-indexed-job.yaml
# and, once the Job has completed, on a machine with the volume mounted:
#   scripts/sweep merge /sweeps/boundary-layer/shard-{1..8} --out /sweeps/boundary-layer/all
apiVersion: batch/v1
kind: Job
metadata:
  name: cadence-sweep
spec:
  completionMode: Indexed
  completions: 8        # the number of shards
  parallelism: 8
  backoffLimit: 16      # a retried pod resumes its shard (same --out)
  template:
    spec:
      restartPolicy: OnFailure
      containers:
        - name: sweep
          image: registry.example.org/cadence:latest
          workingDir: /cadence
          resources:
            requests: { cpu: "2", memory: 4Gi }
          env:
            - name: CADENCE_BIN_DIR
              value: /cadence/target/release
            - name: SHARDS
              value: "8"
          command: ["/bin/bash", "-c"]
          args:
            - >-
              exec scripts/sweep --config config/default.toml
              --param 'fast.ism.boundary_layer=[0,0,0];[0.02,0.035,0.085]'
              --seeds 20 --jobs 2
              --shard "$((JOB_COMPLETION_INDEX + 1))/$SHARDS"
              --out "/sweeps/boundary-layer/shard-$((JOB_COMPLETION_INDEX + 1))"
          volumeMounts:
            - { name: sweeps, mountPath: /sweeps }
            # iceoryx2 keeps its shared memory in /dev/shm: give it room
            - { name: shm, mountPath: /dev/shm }
      volumes:
        - name: sweeps
          persistentVolumeClaim: { claimName: cadence-sweeps }
        - name: shm
          emptyDir: { medium: Memory, sizeLimit: 1Gi }
