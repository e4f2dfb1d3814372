"""The site's front page: where each account starts (the one view that knows both apps)."""

from django.contrib import messages
from django.contrib.auth import views as auth_views
from django.contrib.auth.decorators import login_required
from django.shortcuts import redirect
from django.urls import reverse_lazy

from config.dashboard import dashboard


@login_required
def home(request):
    """A customer's account starts at their portal; the lab's staff at their dashboard."""
    if hasattr(request.user, "membership"):
        return redirect("reports:portal")
    return dashboard(request)


class PasswordChangeView(auth_views.PasswordChangeView):
    """A logged-in user changes their password in the lab's own page (their other sessions end), and is
    told so where they start."""

    success_url = reverse_lazy("home")

    def form_valid(self, form):
        response = super().form_valid(form)
        messages.success(self.request, "Your password is changed. Your other sessions are logged out.")
        return response


class PasswordSetView(auth_views.PasswordResetConfirmView):
    """The invitation link: the new user chooses a password in the lab's own page, then logs in (told so)."""

    success_url = reverse_lazy("login")

    def form_valid(self, form):
        response = super().form_valid(form)
        messages.success(self.request, "Your password is set. Log in with it.")
        return response
