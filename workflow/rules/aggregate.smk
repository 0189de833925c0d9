# Per-release candidate catalogue, its summary, comparisons of releases, the report.


rule aggregate:
    input:
        catalogues=get_release_manifests("classify"),
        stacks=get_release_manifests("cutouts"),
        psf=get_release_manifests("psf"),
    output:
        report(
            "results/{release}/candidates.h5",
            caption="../report/candidates.rst",
            category="Catalogue",
            subcategory="{release}",
        ),
    params:
        catalogues=get_release_catalogues,  # per tile, made by the chunks of the inputs
        stacks=get_release_stacks,
        tiles=get_release_inputs,  # (hashed for the provenance; their jobs depend on them)
        config=config,
    log:
        "logs/{release}/aggregate.log",
    benchmark:
        "benchmarks/{release}/aggregate.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=20,
    conda:
        "../../envs/chitah.yaml"
    script:
        "../scripts/aggregate.py"


rule summary:
    input:
        catalogue="results/{release}/candidates.h5",
        truth=get_truth,
        preselected=get_release_manifests("preselect"),
    output:
        summary=report(
            "results/{release}/summary.json",
            caption="../report/summary.rst",
            category="Summary",
            subcategory="{release}",
        ),
        table=report(
            "results/{release}/candidates.ecsv",
            caption="../report/table.rst",
            category="Catalogue",
            subcategory="{release}",
        ),
        funnel=report(
            "results/{release}/funnel.png",
            caption="../report/funnel.rst",
            category="Summary",
            subcategory="{release}",
        ),
        page="results/{release}/report/summary.html",  # on the report's front page
    params:
        preselected=get_release_preselected,
    log:
        "logs/{release}/summary.log",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    conda:
        "../../envs/chitah.yaml"
    script:
        "../scripts/summary.py"


rule compare:
    input:
        old="results/{old}/candidates.h5",
        new="results/{new}/candidates.h5",
    output:
        report(
            "results/compare/{old}__{new}.ecsv",
            caption="../report/compare.rst",
            category="Releases",
        ),
    wildcard_constraints:
        old=r"[A-Za-z0-9_-]+",
        new=r"[A-Za-z0-9_-]+",
    log:
        "logs/compare/{old}__{new}.log",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    conda:
        "../../envs/chitah.yaml"
    script:
        "../scripts/compare.py"


rule gallery:
    input:
        catalogue="results/{release}/candidates.h5",
        truth=get_truth,
    output:
        figures=report(
            directory("results/{release}/figures"),
            patterns=["{id}.png"],
            caption="../report/figure.rst",
            category="Candidates",
            subcategory=report_figure_subcategory,
            labels=report_figure_labels,
        ),
        quads=report(
            "results/{release}/gallery_quads.png",
            caption="../report/gallery.rst",
            category="Galleries",
            subcategory="{release}",
        ),
        doubles=report(
            "results/{release}/gallery_doubles.png",
            caption="../report/gallery.rst",
            category="Galleries",
            subcategory="{release}",
        ),
        chi2=report(
            "results/{release}/chi2.png",
            caption="../report/chi2.rst",
            category="Summary",
            subcategory="{release}",
        ),
        page="results/{release}/report/candidates.html",  # on the report's front page
        index="results/{release}/report/candidates.json",  # labels the figures
    params:
        settings=get_classify_settings(),
    log:
        "logs/{release}/gallery.log",
    benchmark:
        "benchmarks/{release}/gallery.tsv"
    threads: 2  # processes drawing the figures; more with --set-threads gallery=N
    resources:
        mem_mb=1500,
        runtime=30,
    conda:
        "../../envs/chitah.yaml"
    script:
        "../scripts/gallery.py"


rule export:
    input:
        "results/{release}/candidates.h5",
    output:
        csv="results/{release}/candidates.csv",
        regions="results/{release}/candidates.reg",
    log:
        "logs/{release}/export.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    conda:
        "../../envs/chitah.yaml"
    script:
        "../scripts/export.py"
