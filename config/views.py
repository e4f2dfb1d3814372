"""The site's front page: where each account starts (the one view that knows both apps)."""

from django.contrib import messages
from django.contrib.auth import views as auth_views
from django.contrib.auth.decorators import login_required
from django.contrib.auth.tokens import default_token_generator
from django.contrib.auth.views import INTERNAL_RESET_SESSION_TOKEN
from django.shortcuts import redirect, render
from django.urls import reverse, reverse_lazy
from django.views.decorators.cache import never_cache
from django.views.decorators.debug import sensitive_post_parameters

from accounts.permissions import STAFF_GROUPS as STAFF_ROLES
from accounts.permissions import is_lab_staff
from config.dashboard import dashboard


@login_required
def home(request):
    """A customer's account starts at their portal; the lab's staff at their dashboard."""
    if hasattr(request.user, "membership"):
        return redirect("reports:portal")
    if not is_lab_staff(request.user) and request.user.groups.filter(name__in=STAFF_ROLES).exists():
        # a new colleague whose roles are not confirmed yet
        return render(request, "awaiting_confirmation.html", {"pending": request.user.authorisations.filter(
            awaiting_confirmation=True, revoked_on__isnull=True)})
    return dashboard(request)


class PasswordChangeView(auth_views.PasswordChangeView):
    """A logged-in user changes their password in the lab's own page (their other sessions end), and is
    told so where they start."""

    success_url = reverse_lazy("home")

    def form_valid(self, form):
        response = super().form_valid(form)
        messages.success(self.request, "Your password is changed. Your other sessions are logged out.")
        return response


@never_cache
@sensitive_post_parameters("token")
def invitation(request, uidb64: str):
    """The invitation link: ``/accounts/invitation/<uid>/#<token>``. The token rides in the fragment, which no
    browser sends, so it never reaches a request line or an access log; the page posts it (static/js/
    invitation.js, or the code typed by hand), and a valid one becomes this session's, as Django's own
    reset view keeps it, for the page where the password is chosen."""
    if request.method == "POST":
        token = request.POST.get("token", "").strip()[:100]
        user = auth_views.PasswordResetConfirmView().get_user(uidb64)
        if user is not None and default_token_generator.check_token(user, token):
            request.session[INTERNAL_RESET_SESSION_TOKEN] = token
            return redirect("password_reset_confirm", uidb64=uidb64, token=PasswordSetView.reset_url_token)
        return render(request, "registration/password_reset_confirm.html", {"validlink": False}, status=400)
    return render(request, "registration/invitation.html")


class PasswordSetView(auth_views.PasswordResetConfirmView):
    """Where the invited user chooses a password in the lab's own page, then logs in (told so). Only the
    session's token counts: a token in the address (an old link's, or a guess) is not read."""

    success_url = reverse_lazy("login")

    def dispatch(self, *args, **kwargs):
        if kwargs["token"] != self.reset_url_token:
            return redirect(reverse("invitation", kwargs={"uidb64": kwargs["uidb64"]}))
        return super().dispatch(*args, **kwargs)

    def form_valid(self, form):
        response = super().form_valid(form)
        messages.success(self.request, "Your password is set. Log in with it.")
        return response
