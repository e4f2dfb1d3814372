// Drag and drop onto the r-table picker: dropped files become the input's files.
(function () {
  const zone = document.getElementById("dropzone");
  const input = document.getElementById("id_files");
  const chosen = document.getElementById("chosen");
  if (!zone || !input) return;
  const show = () => {
    chosen.textContent = Array.from(input.files).map((f) => f.name).join(", ");
  };
  ["dragenter", "dragover"].forEach((name) =>
    zone.addEventListener(name, (event) => { event.preventDefault(); zone.classList.add("over"); }));
  ["dragleave", "drop"].forEach((name) =>
    zone.addEventListener(name, () => zone.classList.remove("over")));
  zone.addEventListener("drop", (event) => {
    event.preventDefault();
    const files = new DataTransfer();
    Array.from(event.dataTransfer.files).forEach((file) => files.items.add(file));
    input.files = files.files;
    show();
  });
  input.addEventListener("change", show);
  // back to the page from the browser's history: the files were sent, the picker starts empty again
  // (from the back-forward cache, or a reload whose form the browser refilled: either way it was sent)
  // Only then: on a first visit, files chosen before the page has finished loading stay chosen.
  window.addEventListener("pageshow", (event) => {
    const navigation = performance.getEntriesByType("navigation")[0];
    if (event.persisted || (navigation && ["back_forward", "reload"].includes(navigation.type))) {
      input.value = "";
      show();
    }
  });
})();
