rule simulate:
    output:
        f"{ROOT}/runs/angle~{{angle}}/opening~{{opening}}/model~{{model}}/seed~{{seed}}/scene~{{scene_hash}}.nc",
    log:
        f"{LOGS}/simulate/angle~{{angle}}/opening~{{opening}}/model~{{model}}/seed~{{seed}}/scene~{{scene_hash}}.log",
    params:
        scene=lambda wc, threads: run_scene(wc, threads),
        code=PHYSICS_CODE,  # rerun when the physics code changes
    threads: config["threads_per_run"]
    priority: run_priority
    resources:
        runtime=run_runtime,
        mem_mb=lambda wc: run_memory(wc),
    script:
        "../scripts/simulate.py"
