# The workers: a Job of `parallelism` pods that share the coordinator's queue (the work-queue
# pattern: no completions count; the Job is complete once a pod has exited 0 because the study
# is done and the others have stopped). Each pod runs one simulation per CPU of its limit.
#   kubectl apply -f deploy/kubernetes/workers.yaml
#   kubectl patch job pulsefarm-workers --type merge -p '{"spec":{"parallelism":16}}'
apiVersion: batch/v1
kind: Job
metadata:
  name: pulsefarm-workers
  labels:
    app.kubernetes.io/name: pulsefarm
    app.kubernetes.io/component: worker
spec:
  parallelism: 4
  # Crashes and other failures, counted over the whole Job (75 and evictions are not counted).
  backoffLimit: 6
  podFailurePolicy:
    rules:
      # 78: a bad token or configuration, or a quarantined worker: every new pod would fail the
      # same way.
      - action: FailJob
        onExitCodes:
          containerName: worker
          operator: In
          values: [78]
      # 75: the coordinator was unreachable past the budget, or the pod was told to stop before
      # the study was done (see the command below): start another without counting a failure.
      - action: Ignore
        onExitCodes:
          containerName: worker
          operator: In
          values: [75]
      # Preemption, eviction, node drain: not the worker's fault.
      - action: Ignore
        onPodConditions:
          - type: DisruptionTarget
            status: "True"
  template:
    metadata:
      labels:
        app.kubernetes.io/name: pulsefarm
        app.kubernetes.io/component: worker
    spec:
      restartPolicy: Never
      # SIGTERM: the worker releases unfinished simulations at once and gives finished results
      # 10 s to be acknowledged.
      terminationGracePeriodSeconds: 60
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        # The Secret's files are root's; the group lets the worker read the token.
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: worker
          image: pulsefarm:latest
          # The worker exits 0 both when the study is done and after draining on SIGTERM; to the
          # Job an exit 0 means "done", so a drain on request exits 75 instead and is replaced.
          args:
            - bash
            - -c
            - |
              terminating=0
              trap 'terminating=1; kill -TERM "$pid"' TERM
              worker & pid=$!
              wait "$pid"; status=$?
              if [[ $terminating -eq 1 ]]; then wait "$pid"; status=$?; fi
              if [[ $terminating -eq 1 && $status -eq 0 ]]; then exit 75; fi
              exit "$status"
          env:
            - name: PULSEFARM_URL
              value: http://pulsefarm-coordinator:8080
            - name: PULSEFARM_TOKEN_FILE
              value: /run/secrets/pulsefarm/token
            # One simulation per CPU of the limit below.
            - name: PULSEFARM_SLOTS
              valueFrom:
                resourceFieldRef:
                  containerName: worker
                  resource: limits.cpu
                  divisor: "1"
            - name: PULSEFARM_SPOOL
              value: /var/spool/pulsefarm/spool
          resources:
            requests:
              cpu: "4"
              memory: 4Gi
            limits:
              cpu: "4"
              memory: 4Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: token
              mountPath: /run/secrets/pulsefarm
              readOnly: true
            - name: spool
              mountPath: /var/spool/pulsefarm
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: token
          secret:
            secretName: pulsefarm-token
            defaultMode: 0440
        # Results wait here until acknowledged; a replacement pod starts empty, and the
        # coordinator re-queues what a lost pod held once its lease expires.
        - name: spool
          emptyDir: {}
        - name: tmp
          emptyDir: {}
