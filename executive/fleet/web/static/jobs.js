// The job list: loaded from the API, kept current by the event stream.
(function () {
  const body = document.querySelector("#jobs tbody");
  const rows = new Map();
  function show(job) {
    let row = rows.get(job.id);
    if (!row) {
      row = el("tr", {"id": "job-" + job.id});
      rows.set(job.id, row);
      body.appendChild(row);
    }
    row.replaceChildren(...[job.id, job.pickup, job.delivery, job.state, job.robot || "",
                            job.reason || ""].map((t) => el("td", {}, String(t))));
    row.dataset.state = job.state;
  }
  fetch("/api/jobs?limit=1000").then((r) => r.json()).then((data) => {
    data.jobs.forEach(show);
    document.getElementById("counts").textContent =
      Object.entries(data.counts).map(([k, v]) => k + ": " + v).join(" · ");
  });
  const source = new EventSource("/api/stream");
  source.addEventListener("job", (event) => show(JSON.parse(event.data)));
})();
